#pragma once
// Numeric CSV tables with a header line (e.g. "t,fx,fy,fz").
#include <string>
#include <vector>

namespace robus::io {

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> columns;  // one vector per header column
  std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
  // Index of a column by name; -1 if absent.
  int column(const std::string& name) const;
};

// Read a numeric CSV. Every row must have as many fields as the header, every field must be a
// finite number, and each of `required` must be a header column. Blank lines are skipped, and
// lines starting with '#' are comments. Throws InputError(path, "line N: ...") otherwise,
// including for an empty file or a header with no data rows.
CsvTable read_csv(const std::string& path, const std::vector<std::string>& required = {});

// Format rows of numbers (%.17g round-trips doubles) under a header.
std::string format_csv(const std::vector<std::string>& header,
                       const std::vector<std::vector<double>>& columns);

}  // namespace robus::io
