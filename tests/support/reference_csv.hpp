#pragma once
// Reads the thesis's tables (tests/reference/*.csv, transcribed from ../shared/reference): '#' comment lines,
// a header row, then rows whose first field names the row.
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace helisim::test {

struct CsvTable {
  std::vector<std::string> header;  // without the first column's name
  std::vector<std::string> row_names;
  std::vector<std::vector<std::string>> cells;  // raw cells after the first column
  double number(const std::string& row, const std::string& col) const {
    for (std::size_t i = 0; i < row_names.size(); ++i)
      if (row_names[i] == row)
        for (std::size_t j = 0; j < header.size(); ++j)
          if (header[j] == col) return std::stod(cells[i][j]);
    throw std::out_of_range("no entry " + row + "/" + col);
  }
};

inline CsvTable read_reference(const std::string& name) {
  std::ifstream in(std::string(HELISIM_REFERENCE_DIR) + "/" + name);
  if (!in) throw std::runtime_error("missing reference table " + name);
  CsvTable t;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream ss(line);
    for (std::string f; std::getline(ss, f, ',');) fields.push_back(f);
    if (header) {
      t.header.assign(fields.begin() + 1, fields.end());
      header = false;
    } else {
      t.row_names.push_back(fields[0]);
      t.cells.emplace_back(fields.begin() + 1, fields.end());
    }
  }
  return t;
}

}  // namespace helisim::test
