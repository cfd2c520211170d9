// CSV reader and JSON Schema validation.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "test_support.h"
#include "io/csv.h"
#include "io/json_schema.h"

namespace fs = std::filesystem;
using namespace robus;

namespace {
std::string write_file(const std::string& name, const std::string& text) {
  return test::write_file(test::scratch_dir("csv"), name, text);
}

std::string error_of(const std::string& path, const std::vector<std::string>& req) {
  try {
    io::read_csv(path, req);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Csv, ReadsColumnsByName) {
  const auto p = write_file("ok.csv", "# comment\nt,fx,fy,fz\n0,1,2,3\n\n0.001, -1.5e1 ,2,3\r\n");
  const auto t = io::read_csv(p, {"t", "fz"});
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_DOUBLE_EQ(t.columns[static_cast<std::size_t>(t.column("fx"))][1], -15.0);
  EXPECT_EQ(t.column("nope"), -1);
}

TEST(Csv, MalformedFilesNameTheFileAndTheLine) {
  EXPECT_NE(error_of(write_file("empty.csv", ""), {}).find("empty CSV"), std::string::npos);
  EXPECT_NE(error_of(write_file("header.csv", "t,fx,fy,fz\n"), {}).find("no data rows"), std::string::npos);
  const auto ragged = error_of(write_file("ragged.csv", "t,fx,fy,fz\n0,1,2,3\n1,2,3\n"), {});
  EXPECT_NE(ragged.find("ragged.csv: line 3: 3 fields"), std::string::npos) << ragged;
  const auto nan = error_of(write_file("nan.csv", "t,fx,fy,fz\n0,1,nan,3\n"), {});
  EXPECT_NE(nan.find("column 'fy'"), std::string::npos) << nan;
  const auto text = error_of(write_file("words.csv", "t,fx,fy,fz\n0,one,2,3\n"), {});
  EXPECT_NE(text.find("'one' is not a finite number"), std::string::npos) << text;
  const auto cols = error_of(write_file("cols.csv", "time,fx,fy,fz\n0,1,2,3\n"), {"t", "fx"});
  EXPECT_NE(cols.find("no column 't'"), std::string::npos) << cols;
  const auto bin = error_of(write_file("bin.csv", std::string("t,fx\n\0\x01\x02", 8)), {});
  EXPECT_NE(bin.find("binary data"), std::string::npos) << bin;
}

TEST(Csv, FormatRoundTripsDoubles) {
  const double v = 0.1 + 0.2;
  const auto text = io::format_csv({"a", "b"}, {{v, 1.0}, {-2.5, 1e-300}});
  const auto p = write_file("rt.csv", text);
  const auto t = io::read_csv(p, {"a", "b"});
  EXPECT_EQ(t.columns[0][0], v);
  EXPECT_EQ(t.columns[1][1], 1e-300);
}

TEST(JsonSchema, EmbeddedSchemasAcceptValidAndRejectInvalidDocuments) {
  const auto names = io::schema_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "pod-summary"), names.end());
  nlohmann::json ok = {{"samples", 10}, {"window", 100}, {"sigma_mean_N", {13.9, 0.12, 0.03}},
                       {"ratio12_mean", 100.0}, {"ratio13_mean", 400.0}, {"input", "x.csv"},
                       {"provenance", {{"tool", "pod-extract"}, {"version", "0.1.0"},
                                       {"command_line", "pod-extract x.csv"}, {"created_utc", "now"}}}};
  EXPECT_TRUE(io::schema_errors(ok, "pod-summary").empty());
  auto bad = ok;
  bad["sigma_mean_N"] = {1.0, 2.0};
  EXPECT_FALSE(io::schema_errors(bad, "pod-summary").empty());
  bad = ok;
  bad.erase("window");
  EXPECT_THROW(io::validate_input_json(bad, "pod-summary", "s.json"), InputError);
}

TEST(JsonSchema, ReadJsonFileReportsParseErrors) {
  EXPECT_THROW(io::read_json_file(write_file("bad.json", "{\"a\": [1, 2,}")), InputError);
  EXPECT_THROW(io::read_json_file(write_file("blank.json", "  \n")), InputError);
  EXPECT_EQ(io::read_json_file(write_file("good.json", "{\"a\": 1}"))["a"], 1);
}
