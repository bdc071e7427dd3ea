// The joint log of a capture set. The capture column is text; every other cell goes through core's strict
// numeric CSV parser (the capture cell is replaced by a placeholder number, so its line and column numbers
// and messages stay those of the original file).
#include "naograsp/calibration/joint_log.hpp"

#include <cmath>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/csv.hpp"
#include "naograsp/core/error.hpp"

namespace naograsp::calibration {
namespace {

const char* const kJointNames[] = {"shoulder_pitch", "shoulder_roll", "elbow_yaw", "elbow_roll", "wrist_yaw"};
constexpr int kMinJoints = 4;
constexpr int kMaxJoints = 5;
const char* const kExpectedHeader =
    "capture,shoulder_pitch_{deg|rad},shoulder_roll_{deg|rad},elbow_yaw_{deg|rad},elbow_roll_{deg|rad}"
    "[,wrist_yaw_{deg|rad}]";

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

std::vector<std::string> splitCells(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    cells.push_back(trim(std::string_view(line).substr(start, comma == std::string::npos ? std::string::npos
                                                                                          : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return cells;
}

std::string where(const std::string& source, int line, int col) {
  return source + ":" + std::to_string(line) + ":" + std::to_string(col);
}

// Why `name` cannot be a capture file name, or empty if it can.
std::string badCaptureName(const std::string& name) {
  if (name.empty()) return "empty capture name";
  if (name == "." || name == "..") return "capture '" + name + "' is not a file name";
  for (const char c : name) {
    if (c == '/' || c == '\\') return "capture '" + name + "' has a directory part (give a file name in the capture folder)";
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return "capture name has a control character";
  }
  return "";
}

}  // namespace

JointLog parseJointLog(std::string_view text, const std::string& source_name) {
  JointLog log;
  log.source = source_name;
  std::vector<std::string> header;
  std::string numeric;  // the text with each data row's capture cell replaced by "0"
  numeric.reserve(text.size() + 16);
  std::vector<std::string> captures;
  std::vector<int> capture_lines;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto nl = text.find('\n', pos);
    const std::string_view raw = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    const std::string tl = trim(raw);
    if (tl.empty() || tl[0] == '#') {
      numeric += "\n";
      continue;
    }
    if (header.empty()) {
      header = splitCells(tl);
      const int n = static_cast<int>(header.size());
      if (n < 1 + kMinJoints || n > 1 + kMaxJoints)
        throw ConfigError(where(source_name, line_no, 1) + ": header has " + std::to_string(n) +
                          " columns (expected " + kExpectedHeader + ")");
      if (header[0] != "capture")
        throw ConfigError(where(source_name, line_no, 1) + ": header column '" + header[0] +
                          "' (expected 'capture'; header must be " + kExpectedHeader + ")");
      for (int c = 1; c < n; ++c) {
        const std::string want = kJointNames[c - 1];
        const std::string& got = header[static_cast<std::size_t>(c)];
        const bool deg = got == want + "_deg", rad = got == want + "_rad";
        if (!deg && !rad)
          throw ConfigError(where(source_name, line_no, c + 1) + ": header column '" + got + "' (expected '" + want +
                            "_deg' or '" + want + "_rad'; header must be " + kExpectedHeader + ")");
        log.joint_names.push_back(want);
        log.degrees.push_back(deg);
      }
      numeric += tl + "\n";
      continue;
    }
    const auto comma = tl.find(',');
    const std::string capture = trim(std::string_view(tl).substr(0, comma));
    if (const std::string why = badCaptureName(capture); !why.empty())
      throw ConfigError(where(source_name, line_no, 1) + " (capture): " + why);
    for (std::size_t k = 0; k < captures.size(); ++k)
      if (captures[k] == capture)
        throw ConfigError(where(source_name, line_no, 1) + " (capture): '" + capture + "' is listed twice (first on line " +
                          std::to_string(capture_lines[k]) + ")");
    captures.push_back(capture);
    capture_lines.push_back(line_no);
    numeric += "0" + (comma == std::string::npos ? std::string() : tl.substr(comma)) + "\n";
  }
  if (header.empty())
    throw ConfigError(source_name + ": empty file (expected a header line " + kExpectedHeader + ")");

  const CsvTable t = parseNumericCsv(numeric, source_name, header);
  if (t.rows.empty())
    throw ConfigError(source_name + ": no data rows (expected one line per capture after the header)");
  // Both passes skip the same lines, so rows and captures correspond one to one.
  if (t.rows.size() != captures.size())
    throw ConfigError(source_name + ": internal mismatch of rows and captures");
  const int dof = log.dof();
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    JointLogEntry e;
    e.capture = captures[r];
    e.line = t.line_of_row[r];
    e.joints_rad.resize(dof);
    for (int j = 0; j < dof; ++j) {
      const double v = t.rows[r][static_cast<std::size_t>(j + 1)];
      e.joints_rad[j] = log.degrees[static_cast<std::size_t>(j)] ? v * (kPi / 180.0) : v;
      // A joint angle beyond one turn is a unit mistake (degrees in a _rad column), not an angle.
      if (!(std::abs(e.joints_rad[j]) <= 2.0 * kPi))
        throw ConfigError(where(source_name, e.line, j + 2) + " (" + header[static_cast<std::size_t>(j + 1)] +
                          "): " + std::to_string(v) + " is more than one turn (wrong unit?)");
    }
    log.entries.push_back(std::move(e));
  }
  return log;
}

JointLog readJointLog(const std::string& path) { return parseJointLog(readFile(path), path); }

}  // namespace naograsp::calibration
