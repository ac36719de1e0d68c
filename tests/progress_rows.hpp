// progress.csv as cells, without the two wall-clock columns (wall_s, steps_per_s): what two
// runs of the same config and seed must agree on.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace nlinkrl::test {

// Every line of DIR/progress.csv, the header first, split at commas.
inline std::vector<std::vector<std::string>> progress_cells(const std::string& dir) {
  std::ifstream in(dir + "/progress.csv");
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    cells.resize(cells.size() - 2);
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace nlinkrl::test
