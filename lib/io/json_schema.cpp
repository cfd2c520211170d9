#include "io/json_schema.h"

#include <map>
#include <sstream>

#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/whole_file.h"

namespace robus::io {
namespace detail {
const std::map<std::string, std::string>& embedded_schemas();
}

namespace {

const valijson::Schema& schema(const std::string& name) {
  static std::map<std::string, std::unique_ptr<valijson::Schema>> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return *it->second;
  const auto& all = detail::embedded_schemas();
  auto src = all.find(name);
  if (src == all.end()) throw std::logic_error("no embedded JSON schema named " + name);
  const nlohmann::json doc = nlohmann::json::parse(src->second);
  auto s = std::make_unique<valijson::Schema>();
  valijson::SchemaParser parser;
  valijson::adapters::NlohmannJsonAdapter adapter(doc);
  parser.populateSchema(adapter, *s);
  return *cache.emplace(name, std::move(s)).first->second;
}

}  // namespace

std::vector<std::string> schema_names() {
  std::vector<std::string> names;
  for (const auto& [name, text] : detail::embedded_schemas()) names.push_back(name);
  return names;
}

std::vector<std::string> schema_errors(const nlohmann::json& doc, const std::string& schema_name) {
  valijson::Validator validator;
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter adapter(doc);
  std::vector<std::string> errors;
  if (validator.validate(schema(schema_name), adapter, &results)) return errors;
  valijson::ValidationResults::Error e;
  while (results.popError(e)) {
    std::string where;
    for (const auto& c : e.context) where += c;
    errors.push_back(where + ": " + e.description);
  }
  return errors;
}

void validate_input_json(const nlohmann::json& doc, const std::string& schema_name,
                         const std::string& path) {
  const auto errors = schema_errors(doc, schema_name);
  if (errors.empty()) return;
  std::ostringstream os;
  os << "does not match schema " << schema_name << ": ";
  for (std::size_t i = 0; i < errors.size() && i < 3; ++i) os << (i ? "; " : "") << errors[i];
  throw InputError(path, os.str());
}

nlohmann::json read_json_file(const std::string& path) {
  const std::string text = read_whole_file(path);
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) throw InputError(path, "file is empty");
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path, std::string("not valid JSON: ") + e.what());
  } catch (const nlohmann::json::exception& e) {  // e.g. out_of_range 406: a number like 1e999
    throw InputError(path, std::string("not usable JSON: ") + e.what());
  }
}

void write_json_output(const std::string& path, const nlohmann::json& doc,
                       const std::string& schema_name, bool force) {
  const auto errors = schema_errors(doc, schema_name);
  if (!errors.empty())
    throw RuntimeFailure("internal error: output does not match schema " + schema_name + ": " +
                         errors.front());
  write_text_output(path, doc.dump(2) + "\n", force);
}

}  // namespace robus::io
