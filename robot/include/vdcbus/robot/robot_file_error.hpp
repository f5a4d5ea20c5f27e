// The one error a robot file can cause: it names the file, the line, the key and what is allowed.
#pragma once
#include <stdexcept>
#include <string>

namespace vdc {

class RobotFileError : public std::runtime_error {
public:
    // line: 1-based, 0 if unknown. key: a path such as `modules[2].proximal_link.mass`
    // (module indices count from 0). what() = "FILE:LINE: KEY: problem (allowed: ...)".
    RobotFileError(std::string file, int line, std::string key, std::string problem,
                   std::string allowed);

    const std::string& file() const noexcept { return file_; }
    int line() const noexcept { return line_; }
    const std::string& key() const noexcept { return key_; }
    const std::string& problem() const noexcept { return problem_; }
    const std::string& allowed() const noexcept { return allowed_; }

private:
    std::string file_;
    int line_;
    std::string key_;
    std::string problem_;
    std::string allowed_;
};

}  // namespace vdc
