// The one way a program writes a JSON document: `--json FILE` or `--json -` (stdout), pretty
// printed with 2 spaces and a final newline. Keys keep the order they were inserted in
// (ordered_json), so reports read in the order the code builds them.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

namespace vdc::support {

// The text write_json writes: dump(2), invalid UTF-8 in strings replaced (a device name or a
// file path never makes the report unwritable), "\n" at the end.
std::string json_text(const nlohmann::ordered_json& j);

// One line of a JSON Lines stream (vdc-dump's per-frame output): compact, same replacement,
// no newline.
std::string json_line(const nlohmann::ordered_json& j);

// Write `j` to `path_or_dash` ("-": stdout). Throws std::runtime_error naming the file and the
// system's reason if it cannot be created or written completely.
void write_json(const nlohmann::ordered_json& j, const std::string& path_or_dash);

}  // namespace vdc::support
