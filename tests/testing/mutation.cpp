#include "mutation.hpp"

#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <stdexcept>

namespace engram::testing {
namespace {
std::string readAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::filesystem::path writeCopy(const std::filesystem::path& folder, const std::string& stem,
                                const std::filesystem::path& source, const std::string& bytes) {
  // Keep all extensions (e.g. ".clf.bz2") so format dispatch by name still applies.
  const std::string name = source.filename().string();
  const std::size_t dot = name.find('.');
  const std::string suffix = dot == std::string::npos ? "" : name.substr(dot);
  const std::filesystem::path path = folder / (stem + suffix);
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
  return path;
}

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream stream(text);
  for (std::string line; std::getline(stream, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::istringstream stream(line);
  for (std::string field; stream >> field;) fields.push_back(field);
  return fields;
}

std::string joinFields(const std::vector<std::string>& fields) {
  std::string line;
  for (std::size_t i = 0; i < fields.size(); ++i) line += (i ? " " : "") + fields[i];
  return line;
}
}  // namespace

std::vector<std::filesystem::path> writeMutatedCopies(const std::filesystem::path& source,
                                                      const std::filesystem::path& folder,
                                                      int count, int flips, std::uint32_t seed) {
  const std::string original = readAll(source);
  std::vector<std::filesystem::path> written;
  if (original.size() < 2) return written;
  std::mt19937 random(seed);
  for (int i = 0; i < count; ++i) {
    const std::size_t cut = 1 + (original.size() - 1) * static_cast<std::size_t>(i + 1) /
                                    static_cast<std::size_t>(count + 1);
    written.push_back(writeCopy(folder, "truncated_" + std::to_string(i), source, original.substr(0, cut)));
  }
  std::uniform_int_distribution<std::size_t> position(0, original.size() - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < count; ++i) {
    std::string mutated = original;
    for (int f = 0; f < flips; ++f) mutated[position(random)] = static_cast<char>(byte(random));
    written.push_back(writeCopy(folder, "flipped_" + std::to_string(i), source, mutated));
  }
  return written;
}

std::vector<std::filesystem::path> writeTextLineMutations(const std::filesystem::path& source,
                                                          const std::filesystem::path& folder,
                                                          std::size_t line_index) {
  std::vector<std::string> lines = splitLines(readAll(source));
  std::vector<std::size_t> candidates;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::vector<std::string> fields = splitFields(lines[i]);
    if (fields.size() >= 3 && fields[0][0] != '#') candidates.push_back(i);
  }
  std::vector<std::filesystem::path> written;
  if (candidates.empty()) return written;
  const std::size_t target = candidates[line_index % candidates.size()];
  const std::vector<std::string> fields = splitFields(lines[target]);

  const auto emit = [&](const std::string& stem, const std::string& replacement) {
    std::vector<std::string> copy = lines;
    copy[target] = replacement;
    std::string text;
    for (const std::string& line : copy) text += line + "\n";
    written.push_back(writeCopy(folder, stem, source, text));
  };
  std::vector<std::string> changed = fields;
  emit("cut_line", lines[target].substr(0, lines[target].size() / 2));
  changed = fields;
  changed.back() = "nan";
  emit("nan_field", joinFields(changed));
  changed = fields;
  changed[fields.size() / 2] = "abc";
  emit("text_field", joinFields(changed));
  changed = fields;
  changed.pop_back();
  emit("missing_field", joinFields(changed));
  changed = fields;
  changed.push_back("1.5");
  emit("extra_field", joinFields(changed));
  changed = fields;
  changed[0] = "UNKNOWN_TAG_XYZ";
  emit("unknown_tag", joinFields(changed));
  return written;
}

}  // namespace engram::testing
