// How the operator tools name what a module said: the same words in vdc-scan's table, vdc-ctl's
// lines and their JSON (nlohmann, written with support::write_json).
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "vdcbus/protocol/management.hpp"
#include "vdcbus/station/station.hpp"

namespace vdc::station {

std::string text_of(const std::array<char, 32>& a);
std::string text_of(const std::array<char, 16>& a);
// "compact16,full32"
std::string profiles_text(std::uint8_t bits);
// The first `bytes` bytes of the hash in hex.
std::string hash_prefix(const std::array<std::uint8_t, 32>& h, std::size_t bytes = 8);
// "02:76:64:63:00:01" (Ethernet) or "CAN station 0x80"; "-" for none.
std::string owner_text(const std::array<std::uint8_t, 6>& owner, bool can);
std::string firmware_text(const proto::DiscoveryReply& d);

nlohmann::ordered_json diagnostics_json(const proto::DiagnosticsReply& d, bool can);
nlohmann::ordered_json module_json(const FoundModule& m, bool can);

}  // namespace vdc::station
