#include "io/csv.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "core/errors.h"

namespace robus::io {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  for (char c : line) {
    if (c == ',') {
      out.push_back(field);
      field.clear();
    } else if (c != '\r') {
      field += c;
    }
  }
  out.push_back(field);
  for (auto& f : out) {
    const auto b = f.find_first_not_of(" \t");
    const auto e = f.find_last_not_of(" \t");
    f = b == std::string::npos ? "" : f.substr(b, e - b + 1);
  }
  return out;
}

}  // namespace

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

CsvTable read_csv(const std::string& path, const std::vector<std::string>& required) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, "cannot open file");
  CsvTable table;
  std::string line;
  std::size_t lineno = 0;
  bool have_header = false;
  while (std::getline(f, line)) {
    ++lineno;
    if (line.find('\0') != std::string::npos)
      throw InputError(path, "line " + std::to_string(lineno) + ": binary data, not CSV text");
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    auto fields = split(line);
    if (!have_header) {
      for (const auto& h : fields)
        if (h.empty()) throw InputError(path, "line " + std::to_string(lineno) + ": empty column name in header");
      table.header = fields;
      table.columns.assign(fields.size(), {});
      have_header = true;
      for (const auto& r : required)
        if (table.column(r) < 0)
          throw InputError(path, "header has no column '" + r + "' (header: " + line + ")");
      continue;
    }
    if (fields.size() != table.header.size())
      throw InputError(path, "line " + std::to_string(lineno) + ": " + std::to_string(fields.size()) +
                                 " fields, the header has " + std::to_string(table.header.size()));
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const char* s = fields[i].c_str();
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(s, &end);
      if (fields[i].empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
        throw InputError(path, "line " + std::to_string(lineno) + ", column '" + table.header[i] +
                                   "': '" + fields[i] + "' is not a finite number");
      table.columns[i].push_back(v);
    }
  }
  if (!have_header) throw InputError(path, "empty CSV file (no header)");
  if (table.rows() == 0) throw InputError(path, "CSV file has a header but no data rows");
  return table;
}

std::string format_csv(const std::vector<std::string>& header,
                       const std::vector<std::vector<double>>& columns) {
  std::string out;
  for (std::size_t i = 0; i < header.size(); ++i) out += (i ? "," : "") + header[i];
  out += '\n';
  const std::size_t rows = columns.empty() ? 0 : columns.front().size();
  char buf[32];
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      std::snprintf(buf, sizeof buf, "%.17g", columns[c][r]);
      if (c) out += ',';
      out += buf;
    }
    out += '\n';
  }
  return out;
}

}  // namespace robus::io
