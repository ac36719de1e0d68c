// results.csv of a sweep: one line per finished training. Each line is appended with a single
// write(2) on an O_APPEND descriptor and fsync'd, so a crash leaves only whole lines behind;
// should a line still be torn (a crash mid-write), the next load drops it and rewrites the
// file atomically without it. Values never contain commas (SweepSpec labels), so no quoting.
#pragma once

#include <functional>
#include <mutex>
#include <string>
#include <vector>

namespace nlinkrl {

struct ResultRow {
  long cell = -1;                   // first column
  std::vector<std::string> fields;  // every column, the cell index included
};

// What is wrong with one row (its fields, the cell index first), or "" when nothing is: the
// sweep's own check of its columns and types (sweep_runner.hpp results_row_check).
using ResultRowCheck = std::function<std::string(const std::vector<std::string>& fields)>;

// Reads a results file whose first line must be `header`. Only a last line without its final
// newline is torn (a crash mid-write): counted in `torn`, not returned. Any other line that
// has not the header's number of fields, a whole cell index, or passes not `check`, is a
// UserError naming the file and the line ("'R' line 7: ..."), never dropped or counted done.
std::vector<ResultRow> parse_results(const std::string& text, const std::string& path, const std::string& header,
                                     const ResultRowCheck& check, int* torn = nullptr);
std::vector<ResultRow> read_results(const std::string& path, const std::string& header, const ResultRowCheck& check,
                                    int* torn = nullptr);

class ResultsFile {
 public:
  // Opens `path` for appending; creates it with `header` when absent. UserError when an
  // existing file has another header (another sweep) or a bad row (read_results). A torn
  // last line is removed first.
  ResultsFile(std::string path, const std::string& header, const ResultRowCheck& check = {});
  ~ResultsFile();
  ResultsFile(const ResultsFile&) = delete;
  ResultsFile& operator=(const ResultsFile&) = delete;

  const std::vector<ResultRow>& rows() const { return rows_; }  // as loaded
  int repaired() const { return torn_; }
  void append(const std::vector<std::string>& fields);  // thread-safe, durable on return

 private:
  std::string path_;
  int fd_ = -1, torn_ = 0;
  std::size_t columns_ = 0;
  std::vector<ResultRow> rows_;
  std::mutex mutex_;
};

std::string join_csv(const std::vector<std::string>& fields);

}  // namespace nlinkrl
