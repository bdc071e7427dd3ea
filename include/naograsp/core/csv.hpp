#pragma once
/// \file A strict reader for numeric CSV files with a header line (calibration pairs, joint logs).

#include <string>
#include <vector>

namespace naograsp {

/// A numeric table: column names from the header and one row of values per data line.
struct CsvTable {
  std::string path;                          ///< Source file, for messages.
  std::vector<std::string> header;           ///< Column names, trimmed.
  std::vector<std::vector<double>> rows;     ///< Values; every row has header.size() entries.
  std::vector<int> line_of_row;              ///< 1-based line number of each row in the file.

  /// Index of a column, or -1.
  int column(const std::string& name) const;
};

/// Reads `path`. `required` columns must appear in the header, in that order, as its first columns;
/// `optional` may follow them; no other column is accepted. Blank lines and lines starting with '#' are
/// skipped. Every cell must be a finite number. Throws ConfigError "path:line:col: reason" on any error,
/// IoError if the file cannot be read.
CsvTable readNumericCsv(const std::string& path, const std::vector<std::string>& required,
                        const std::vector<std::string>& optional = {});

/// Parses a CSV text (as readNumericCsv, `source` names it in messages).
CsvTable parseNumericCsv(const std::string& text, const std::string& source,
                         const std::vector<std::string>& required, const std::vector<std::string>& optional = {});

}  // namespace naograsp
