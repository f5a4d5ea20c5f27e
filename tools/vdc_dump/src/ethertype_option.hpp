// The --ethertype value of vdc-dump and vdc-replay: decimal, 0x hex or 0 octal, 0x0600-0xFFFF
// (below 0x0600 the field is an IEEE 802.3 length, not a type).
#pragma once
#include <cstdint>
#include <string>

namespace vdc::dump {

bool parse_ethertype(const std::string& text, std::uint16_t& out);

}  // namespace vdc::dump
