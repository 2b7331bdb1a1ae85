#pragma once
// A named numeric table: one curve of the analysis, written out as one CSV file.
#include <stdexcept>
#include <string>
#include <vector>

namespace packrelax::analysis {

struct Table {
  std::string name;                       // file stem, e.g. "gr" → gr.csv
  std::string description;                // one line: what it is, units
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;  // each of columns.size(); NaN is written as an empty cell

  bool empty() const { return rows.empty(); }
  std::size_t size() const { return rows.size(); }
  std::size_t column_index(const std::string& c) const {
    for (std::size_t k = 0; k < columns.size(); ++k)
      if (columns[k] == c) return k;
    throw std::out_of_range("table " + name + " has no column " + c);
  }
  std::vector<double> column(const std::string& c) const {
    const std::size_t k = column_index(c);
    std::vector<double> out;
    out.reserve(rows.size());
    for (const auto& r : rows) out.push_back(r[k]);
    return out;
  }
};

}  // namespace packrelax::analysis
