// A downstream program: builds a frame, runs Rtabmap::process() once, checks the result, and
// loads the simulator's built-in building.
#include <engram/rtabmap.hpp>
#include <engram/sim/floor_plan.hpp>
#include <engram/version.hpp>

#include <iostream>

int main() {
  engram::Rtabmap rtabmap;
  engram::SensorData frame;
  frame.id = 1;
  frame.image = cv::Mat(48, 64, CV_8UC1, cv::Scalar(128));
  const engram::ProcessResult result = rtabmap.process(frame);
  if (result.frames_processed != 1) {
    std::cerr << "expected 1 frame processed, got " << result.frames_processed << '\n';
    return 1;
  }
  const engram::sim::FloorPlan plan = engram::sim::defaultFloorPlan();
  if (plan.walls.empty() || plan.sessions.size() != 5) {
    std::cerr << "the built-in floor plan has " << plan.walls.size() << " walls and "
              << plan.sessions.size() << " sessions\n";
    return 1;
  }
  std::cout << "engram " << engram::kVersion << ": processed " << result.frames_processed
            << " frame\n";
  return 0;
}
