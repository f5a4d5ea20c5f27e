// How vdc-dump prints a decoded frame and a capture summary: text for people, JSON (one
// object per line) for scripts. Field keys carry their unit (joint_position_rad, ...).
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "frame.hpp"
#include "summary.hpp"

namespace vdc::dump {

// "SECONDS.NANOSECONDS", as in every line.
std::string timestamp_text(std::int64_t ns);

nlohmann::ordered_json frame_json(const DecodedFrame& f);
// The line (or block) of one message, stamped with the epoch time (timestamp_text) or with
// `stamp` (time_format.hpp; "" for none).
std::string frame_text(const DecodedFrame& f);
std::string frame_text(const DecodedFrame& f, const std::string& stamp);
// The same without the stamp: every part starts with a space.
std::string frame_body_text(const DecodedFrame& f);

nlohmann::ordered_json summary_json(const Summary& s);
std::string summary_text(const Summary& s);

}  // namespace vdc::dump
