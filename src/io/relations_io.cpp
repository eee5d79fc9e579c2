#include "engram/io/relations_io.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <locale>

#include "engram/core/errors.hpp"
#include "internal/line_reader.hpp"
#include "text_fields.hpp"

namespace engram::io {

std::vector<Relation> readRelations(const std::string& path) {
  constexpr std::string_view kWhat = "relation";
  LineReader reader(path);
  std::vector<Relation> relations;
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    const TextFields fields(line, path, reader.lineNumber());
    fields.requireCount(8, kWhat);
    double v[8];
    for (std::size_t i = 0; i < 8; ++i) v[i] = fields.finiteDouble(i, kWhat);
    relations.push_back({v[0], v[1], makeTransform(v[2], v[3], v[4], v[5], v[6], v[7])});
  }
  return relations;
}

void writeRelations(const std::vector<Relation>& relations, const std::string& path) {
  std::ofstream out(path, std::ios::out | std::ios::trunc);
  if (!out) throw IoError(path, "cannot open for writing");
  out.imbue(std::locale::classic());
  out << std::setprecision(std::numeric_limits<double>::max_digits10);
  for (std::size_t k = 0; k < relations.size(); ++k) {
    const Relation& relation = relations[k];
    if (!std::isfinite(relation.first_stamp) || !std::isfinite(relation.second_stamp) ||
        !isValidRigid(relation.motion)) {
      throw DataError("writing " + path + ": relation " + std::to_string(k) +
                      " has a non-finite stamp or is not a rigid transform");
    }
    const XyzRpy m = toXyzRpy(relation.motion);
    out << relation.first_stamp << ' ' << relation.second_stamp << ' ' << m.x << ' ' << m.y << ' '
        << m.z << ' ' << m.roll << ' ' << m.pitch << ' ' << m.yaw << '\n';
  }
  out.close();
  if (!out) throw IoError(path, "write failed (disk full or file system error?)");
}

}  // namespace engram::io
