#include "vdcbus/robot/robot_file_error.hpp"

#include <utility>

namespace vdc {

namespace {
std::string format_message(const std::string& file, int line, const std::string& key,
                           const std::string& problem, const std::string& allowed) {
    return file + ":" + std::to_string(line) + ": " + key + ": " + problem +
           " (allowed: " + allowed + ")";
}
}  // namespace

RobotFileError::RobotFileError(std::string file, int line, std::string key, std::string problem,
                               std::string allowed)
    : std::runtime_error(format_message(file, line, key, problem, allowed)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      problem_(std::move(problem)),
      allowed_(std::move(allowed)) {}

}  // namespace vdc
