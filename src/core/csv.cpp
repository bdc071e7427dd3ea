#include "naograsp/core/csv.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp {

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> splitCells(const std::string& line) {
  // As getline(',') over the line: "a,b," has three cells, "" none.
  std::vector<std::string> cells;
  if (line.empty()) return cells;
  std::size_t b = 0;
  while (true) {
    const std::size_t c = line.find(',', b);
    cells.push_back(trim(line.substr(b, c == std::string::npos ? std::string::npos : c - b)));
    if (c == std::string::npos) break;
    b = c + 1;
  }
  return cells;
}

std::string joinNames(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
  return s;
}

}  // namespace

CsvTable parseNumericCsv(const std::string& text, const std::string& source, const std::vector<std::string>& required,
                         const std::vector<std::string>& optional) {
  CsvTable t;
  t.path = source;
  // A UTF-8 byte order mark (spreadsheets write one) is not part of the first header name.
  const bool bom = text.compare(0, 3, "\xEF\xBB\xBF") == 0;
  std::istringstream in(bom ? text.substr(3) : text);
  std::string line;
  int line_no = 0;
  bool have_header = false;
  const std::string expected = joinNames(required) + (optional.empty() ? "" : "[," + joinNames(optional) + "]");
  while (std::getline(in, line)) {
    ++line_no;
    const std::string tl = trim(line);
    if (tl.empty() || tl[0] == '#') continue;
    const auto cells = splitCells(tl);
    auto whereAt = [&] { return source + ":" + std::to_string(line_no); };  // built only for a message
    if (!have_header) {
      const std::string where = whereAt();
      if (cells.size() < required.size() || cells.size() > required.size() + optional.size())
        throw ConfigError(where + ": header has " + std::to_string(cells.size()) + " columns (expected " + expected +
                          ")");
      for (std::size_t i = 0; i < cells.size(); ++i) {
        const std::string& want = i < required.size() ? required[i] : optional[i - required.size()];
        if (cells[i] != want)
          throw ConfigError(where + ":" + std::to_string(i + 1) + ": header column '" + printableLine(cells[i], 80) + "' (expected '" +
                            want + "'; header must be " + expected + ")");
      }
      t.header = cells;
      have_header = true;
      continue;
    }
    if (cells.size() != t.header.size())
      throw ConfigError(whereAt() + ": " + std::to_string(cells.size()) + " columns (expected " +
                        std::to_string(t.header.size()) + ": " + joinNames(t.header) + ")");
    std::vector<double> row(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const std::string& c = cells[i];
      auto col = [&] { return whereAt() + ":" + std::to_string(i + 1) + " (" + t.header[i] + ")"; };
      if (c.empty()) throw ConfigError(col() + ": empty cell");
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(c.c_str(), &end);
      if (end != c.c_str() + c.size()) throw ConfigError(col() + ": '" + printableLine(c, 80) + "' is not a number");
      if (!std::isfinite(v) || errno == ERANGE) throw ConfigError(col() + ": '" + printableLine(c, 80) + "' is not a finite number");
      row[i] = v;
    }
    t.rows.push_back(std::move(row));
    t.line_of_row.push_back(line_no);
  }
  if (!have_header) throw ConfigError(source + ": empty file (expected a header line " + expected + ")");
  return t;
}

CsvTable readNumericCsv(const std::string& path, const std::vector<std::string>& required,
                        const std::vector<std::string>& optional) {
  return parseNumericCsv(readFile(path), path, required, optional);
}

}  // namespace naograsp
