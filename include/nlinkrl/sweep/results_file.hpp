// results.csv of a sweep: one line per finished training. Each line is appended with a single
// write(2) on an O_APPEND descriptor and fsync'd, so a crash leaves only whole lines behind;
// should a line still be torn (a crash mid-write), the next load drops it and rewrites the
// file atomically without it. Values never contain commas (SweepSpec labels), so no quoting.
#pragma once

#include <mutex>
#include <string>
#include <vector>

namespace nlinkrl {

struct ResultRow {
  long cell = -1;                   // first column
  std::vector<std::string> fields;  // every column, the cell index included
};

// Reads a results file; `header` receives its first line. Lines without the header's number
// of fields, or without a final newline, are torn: counted in `torn`, not returned.
std::vector<ResultRow> read_results(const std::string& path, std::string& header, int* torn = nullptr);

class ResultsFile {
 public:
  // Opens `path` for appending; creates it with `header` when absent. UserError when an
  // existing file has another header (another sweep). Torn lines are removed first.
  ResultsFile(std::string path, const std::string& header);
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
