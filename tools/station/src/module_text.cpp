#include "vdcbus/station/module_text.hpp"

#include <cstdio>

#include "vdcbus/drivers/transport.hpp"

namespace vdc::station {

std::string text_of(const std::array<char, 32>& a) { return {a.data(), proto::fixed_text_length(a)}; }
std::string text_of(const std::array<char, 16>& a) { return {a.data(), proto::fixed_text_length(a)}; }

std::string profiles_text(std::uint8_t bits) {
    std::string s;
    if (bits & proto::kProfileCompact16Bit) s += "compact16";
    if (bits & proto::kProfileFull32Bit) s += s.empty() ? "full32" : ",full32";
    return s.empty() ? "none" : s;
}

std::string hash_prefix(const std::array<std::uint8_t, 32>& h, std::size_t bytes) {
    std::string s;
    char b[3];
    for (std::size_t i = 0; i < bytes && i < h.size(); ++i) {
        std::snprintf(b, sizeof b, "%02x", h[i]);
        s += b;
    }
    return s;
}

std::string owner_text(const std::array<std::uint8_t, 6>& owner, bool can) {
    if (owner == std::array<std::uint8_t, 6>{}) return "-";
    if (can) {
        char b[24];
        std::snprintf(b, sizeof b, "CAN station 0x%02x", owner[0]);
        return b;
    }
    return drv::to_string(drv::MacAddress(owner));
}

std::string firmware_text(const proto::DiscoveryReply& d) {
    return std::to_string(d.firmware_major) + "." + std::to_string(d.firmware_minor) + "." +
           std::to_string(d.firmware_patch);
}

nlohmann::ordered_json diagnostics_json(const proto::DiagnosticsReply& d, bool can) {
    nlohmann::ordered_json j;
    j["state"] = proto::to_string(d.state);
    j["fault_bits"] = d.fault_bits;
    j["faults"] = proto::fault_text(d.fault_bits);
    j["owned"] = (d.flags & proto::kDiagOwned) != 0;
    j["confirmed"] = (d.flags & proto::kDiagConfirmed) != 0;
    j["session"] = d.session;
    j["owner"] = owner_text(d.owner, can);
    j["watchdog_periods"] = d.watchdog_periods;
    j["saturation_count"] = d.saturation_count;
    nlohmann::ordered_json c;
    for (std::size_t i = 0; i < proto::diag::count; ++i) c[proto::diagnostic_counter_name(i)] = d.counters[i];
    j["counters"] = c;
    return j;
}

nlohmann::ordered_json module_json(const FoundModule& m, bool can) {
    nlohmann::ordered_json j;
    j["address"] = m.address;
    j["station"] = drv::to_string(m.station);
    j["name"] = text_of(m.discovery.name);
    j["serial"] = text_of(m.discovery.serial);
    j["firmware"] = firmware_text(m.discovery);
    j["state"] = proto::to_string(m.discovery.state);
    j["profiles"] = profiles_text(m.discovery.profiles);
    j["descriptor_length"] = m.discovery.descriptor_length;
    j["descriptor_hash"] = hash_prefix(m.discovery.descriptor_hash, 32);
    j["diagnostics"] = m.diagnostics ? diagnostics_json(*m.diagnostics, can) : nlohmann::ordered_json();
    if (m.descriptor) j["descriptor"] = *m.descriptor;
    return j;
}

}  // namespace vdc::station
