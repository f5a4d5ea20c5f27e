// The client side of a running vdc-master's status socket (docs/master.md, "Live status"):
// connect, send "status\n", read the one JSON answer until the master closes the connection.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

namespace vdc::ctl {

// Throws std::runtime_error naming the socket and what went wrong (no master there, no answer
// within `timeout_ms`, not JSON).
nlohmann::ordered_json query_master_status(const std::string& socket_path, int timeout_ms = 2000);

// The answer as a few lines for a person: cycle, timing, loss, one line per module.
std::string status_text(const nlohmann::ordered_json& status);

}  // namespace vdc::ctl
