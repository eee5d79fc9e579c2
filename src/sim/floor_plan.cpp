#include "engram/sim/floor_plan.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <utility>

#include "engram/core/errors.hpp"

namespace engram::sim {

Eigen::AlignedBox2d FloorPlan::bounds() const {
  Eigen::AlignedBox2d box;
  for (const WallSegment& segment : walls) {
    box.extend(segment.a);
    box.extend(segment.b);
  }
  for (const auto& path : sessions) {
    for (const Eigen::Vector2d& point : path) box.extend(point);
  }
  return box;
}

namespace {

struct Statement {
  std::vector<std::string> words;
  std::size_t line = 0;
};

class Parser {
 public:
  Parser(std::string source) : source_(std::move(source)) {}

  FloorPlan parse(std::istream& input) {
    std::string text;
    std::size_t line = 0;
    while (std::getline(input, text)) {
      ++line;
      const std::size_t comment = text.find('#');
      if (comment != std::string::npos) text.resize(comment);
      std::istringstream words(text);
      Statement statement;
      statement.line = line;
      for (std::string word; words >> word;) statement.words.push_back(word);
      if (!statement.words.empty()) apply(statement);
    }
    if (plan_.walls.empty()) throw ParseError(source_, 0, "the plan has no wall");
    return std::move(plan_);
  }

 private:
  [[noreturn]] void fail(const Statement& statement, const std::string& what) const {
    throw ParseError(source_, statement.line, what);
  }

  double number(const Statement& statement, std::size_t index, const char* what) const {
    if (index >= statement.words.size()) fail(statement, std::string("missing ") + what);
    const std::string& word = statement.words[index];
    char* end = nullptr;
    const double value = std::strtod(word.c_str(), &end);
    if (end != word.c_str() + word.size() || !std::isfinite(value)) {
      fail(statement, std::string(what) + ": '" + word + "' is not a finite number");
    }
    return value;
  }

  void apply(const Statement& statement) {
    const std::string& keyword = statement.words[0];
    if (keyword == "height") {
      const double height = number(statement, 1, "ceiling height");
      if (!(height > 0.0)) fail(statement, "ceiling height must be > 0");
      if (statement.words.size() > 2) fail(statement, "height takes one number");
      plan_.height = height;
    } else if (keyword == "wall") {
      addWall(statement);
    } else if (keyword == "session") {
      if (statement.words.size() < 5 || statement.words.size() % 2 == 0) {
        fail(statement, "session takes x y pairs, at least two waypoints");
      }
      std::vector<Eigen::Vector2d> path;
      for (std::size_t k = 1; k + 1 < statement.words.size(); k += 2) {
        path.emplace_back(number(statement, k, "waypoint x"),
                          number(statement, k + 1, "waypoint y"));
        if (path.size() >= 2 && (path.back() - path[path.size() - 2]).norm() < 1e-9) {
          fail(statement, "waypoints " + std::to_string(path.size() - 1) + " and " +
                              std::to_string(path.size()) + " coincide (a leg needs a direction)");
        }
      }
      plan_.sessions.push_back(std::move(path));
    } else {
      fail(statement, "unknown statement '" + keyword + "' (height, wall or session)");
    }
  }

  // wall X1 Y1 X2 Y2 [door OFFSET WIDTH]...
  void addWall(const Statement& statement) {
    const Eigen::Vector2d a(number(statement, 1, "wall x1"), number(statement, 2, "wall y1"));
    const Eigen::Vector2d b(number(statement, 3, "wall x2"), number(statement, 4, "wall y2"));
    const double length = (b - a).norm();
    if (!(length > 1e-6)) fail(statement, "the wall has zero length");
    std::vector<std::pair<double, double>> doors;  // [start, end] along the wall
    for (std::size_t k = 5; k < statement.words.size(); k += 3) {
      if (statement.words[k] != "door")
        fail(statement, "expected 'door OFFSET WIDTH', got '" + statement.words[k] + "'");
      const double offset = number(statement, k + 1, "door offset");
      const double width = number(statement, k + 2, "door width");
      if (!(width > 0.0) || offset < 0.0 || offset + width > length + 1e-9) {
        fail(statement,
             "the door must lie on its wall: offset >= 0, width > 0, offset + width <= " +
                 std::to_string(length));
      }
      doors.emplace_back(offset, offset + width);
    }
    std::sort(doors.begin(), doors.end());
    for (std::size_t k = 1; k < doors.size(); ++k) {
      if (doors[k].first < doors[k - 1].second) fail(statement, "two doors of the wall overlap");
    }
    const Eigen::Vector2d direction = (b - a) / length;
    const int wall = plan_.wall_count++;
    double start = 0.0;
    const auto addSegment = [&](double from, double to) {
      if (to - from <= 1e-9) return;
      WallSegment segment;
      segment.a = a + from * direction;
      segment.b = a + to * direction;
      segment.wall = wall;
      segment.u0 = from;
      segment.line = static_cast<int>(statement.line);
      segment.starts_at_door = from > 0.0;
      segment.ends_at_door = to < length;
      plan_.walls.push_back(segment);
    };

    for (const auto& [door_start, door_end] : doors) {
      addSegment(start, door_start);
      start = door_end;
    }
    addSegment(start, length);
  }

  std::string source_;
  FloorPlan plan_;
};

}  // namespace

FloorPlan parseFloorPlan(std::istream& input, const std::string& source) {
  return Parser(source).parse(input);
}

FloorPlan readFloorPlan(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw IoError(path, "cannot open the floor plan");
  return parseFloorPlan(file, path);
}

const std::string& defaultFloorPlanText() {
  // 60 m x 40 m: rooms along the outer walls, a ring corridor (2.5 m wide, centre line on the
  // rectangle (8.75, 8.75)-(51.25, 31.25)), an inner block of rooms split by a central corridor
  // (y = 19 to 21) that opens onto the ring at both ends. Doors are 0.9 m, all alike.
  static const std::string text = R"(# Engram's built-in floor plan (docs/floor_plan.md)
height 2.5
# outer walls
wall 0 0 60 0
wall 60 0 60 40
wall 60 40 0 40
wall 0 40 0 0
# the ring corridor's outer side, a door into every outer room
wall 7.5 7.5 52.5 7.5 door 5.8 0.9 door 15.8 0.9 door 25.8 0.9 door 35.8 0.9
wall 52.5 7.5 52.5 32.5 door 4.3 0.9 door 12.3 0.9 door 20.3 0.9
wall 52.5 32.5 7.5 32.5 door 5.8 0.9 door 15.8 0.9 door 25.8 0.9 door 35.8 0.9
wall 7.5 32.5 7.5 7.5 door 4.3 0.9 door 12.3 0.9 door 20.3 0.9
# outer rooms: partitions
wall 17.5 0 17.5 7.5
wall 27.5 0 27.5 7.5
wall 37.5 0 37.5 7.5
wall 47.5 0 47.5 7.5
wall 17.5 32.5 17.5 40
wall 27.5 32.5 27.5 40
wall 37.5 32.5 37.5 40
wall 47.5 32.5 47.5 40
wall 0 15.5 7.5 15.5
wall 0 24.5 7.5 24.5
wall 52.5 15.5 60 15.5
wall 52.5 24.5 60 24.5
# the inner block: its outer side with the central corridor's openings, rooms off both sides
wall 10 10 50 10 door 4.5 0.9 door 14.5 0.9 door 24.5 0.9 door 34.5 0.9
wall 50 10 50 19
wall 50 21 50 30
wall 50 30 10 30 door 4.5 0.9 door 14.5 0.9 door 24.5 0.9 door 34.5 0.9
wall 10 30 10 21
wall 10 19 10 10
wall 10 19 50 19 door 8 0.9 door 22 0.9 door 31 0.9
wall 10 21 50 21 door 9 0.9 door 19 0.9 door 32 0.9
wall 20 10 20 19
wall 30 10 30 19
wall 40 10 40 19
wall 20 21 20 30
wall 30 21 30 30
wall 40 21 40 30
# sessions: robot paths, each starting somewhere else and revisiting the others' corridors
session 8.75 8.75 51.25 8.75 51.25 31.25 8.75 31.25 8.75 8.75 8.75 20 51.25 20 51.25 8.75 30 8.75
session 51.25 25 51.25 20 8.75 20 8.75 31.25 51.25 31.25 51.25 8.75 40 8.75
session 30 8.75 8.75 8.75 8.75 31.25 51.25 31.25 51.25 20 20 20
session 51.25 31.25 8.75 31.25 8.75 8.75 51.25 8.75 51.25 20 20 20
session 20 20 8.75 20 8.75 8.75 40 8.75 51.25 8.75 51.25 31.25 20 31.25
)";
  return text;
}

FloorPlan defaultFloorPlan() {
  std::istringstream input(defaultFloorPlanText());
  return parseFloorPlan(input, "<built-in floor plan>");
}

}  // namespace engram::sim
