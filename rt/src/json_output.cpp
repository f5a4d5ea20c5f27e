#include "vdcbus/support/json_output.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace vdc::support {

std::string json_text(const nlohmann::ordered_json& j) {
    return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

std::string json_line(const nlohmann::ordered_json& j) {
    return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

void write_json(const nlohmann::ordered_json& j, const std::string& path_or_dash) {
    const std::string text = json_text(j);
    const bool to_stdout = path_or_dash == "-";
    const std::string name = to_stdout ? std::string("standard output") : path_or_dash;
    std::FILE* f = to_stdout ? stdout : std::fopen(path_or_dash.c_str(), "w");
    if (!f) throw std::runtime_error("--json " + name + ": cannot create: " + std::strerror(errno));
    const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    const int write_errno = errno;
    // fclose/fflush report what the buffer could not write (a full disk shows up here).
    const bool closed = to_stdout ? std::fflush(f) == 0 : std::fclose(f) == 0;
    if (!written || !closed)
        throw std::runtime_error("--json " + name + ": cannot write: " + std::strerror(written ? errno : write_errno));
}

}  // namespace vdc::support
