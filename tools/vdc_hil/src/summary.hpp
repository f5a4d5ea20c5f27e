// The merged JSON report of a run and its human summary.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

namespace vdc::hil {

// The keys every report has at the top level of --json (from the master's summary, docs/hil.md).
const char* const* required_summary_keys();

// Reads a JSON file; null if it is missing or unreadable (`error` says why).
nlohmann::json read_json_file(const std::string& path, std::string* error = nullptr);
// Written with support::write_json.

// Human summary (several lines) of the merged report.
std::string human_summary(const nlohmann::json& report);

}  // namespace vdc::hil
