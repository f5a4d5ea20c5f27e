// PDO parameters (CiA 301, 7.5.2.35-38): communication parameters at 0x1400 + n - 1 (RPDO n)
// and 0x1800 + n - 1 (TPDO n), sub 1 COB-ID (bit 31 = not valid), sub 2 transmission type;
// mapping parameters at 0x1600 + n - 1 and 0x1A00 + n - 1, sub 0 = number of entries, sub 1..8
// = 0xIIIISSLL (index, sub-index, length in bits).
//
// Configuring a PDO from the master is a fixed sequence of SDO writes (CiA 301 7.5.2.36):
// disable it (COB-ID bit 31), set the transmission type, clear the entry count, write the
// entries, set the count, re-enable it with its COB-ID.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace vdc::canopen {

inline constexpr std::size_t kMaxPdoEntries = 8;
inline constexpr unsigned kMaxPdoBits = 64;

struct PdoMapEntry {
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    std::uint8_t bits = 0;
    friend bool operator==(const PdoMapEntry&, const PdoMapEntry&) = default;
};
constexpr std::uint32_t encode_map_entry(const PdoMapEntry& e) noexcept {
    return (static_cast<std::uint32_t>(e.index) << 16) | (static_cast<std::uint32_t>(e.sub) << 8) | e.bits;
}
constexpr PdoMapEntry decode_map_entry(std::uint32_t v) noexcept {
    return {static_cast<std::uint16_t>(v >> 16), static_cast<std::uint8_t>(v >> 8), static_cast<std::uint8_t>(v)};
}

enum class PdoDirection : std::uint8_t { rpdo, tpdo };  // seen from the device: RPDO received, TPDO sent

constexpr std::uint16_t pdo_comm_index(PdoDirection d, unsigned n) noexcept {
    return static_cast<std::uint16_t>((d == PdoDirection::rpdo ? 0x1400 : 0x1800) + n - 1);
}
constexpr std::uint16_t pdo_map_index(PdoDirection d, unsigned n) noexcept {
    return static_cast<std::uint16_t>((d == PdoDirection::rpdo ? 0x1600 : 0x1A00) + n - 1);
}

// Transmission type 1..240: synchronous, every n-th SYNC; 0: synchronous, acyclic; 254/255:
// event-driven (an RPDO acts when it arrives, not at the next SYNC).
inline constexpr std::uint8_t kTransmissionSyncEvery = 1;
inline constexpr std::uint8_t kTransmissionEvent = 255;
inline constexpr std::uint8_t kTransmissionEventDrivenMin = 254;  // 254 and 255 are event-driven

struct PdoConfig {
    PdoDirection direction = PdoDirection::rpdo;
    unsigned number = 1;       // 1..4
    std::uint32_t cob_id = 0;  // without bit 31
    std::uint8_t transmission_type = kTransmissionSyncEvery;
    std::vector<PdoMapEntry> entries;  // at most 8, at most 64 bits together
};

struct SdoWrite {
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    std::uint32_t value = 0;
    std::uint8_t size = 0;  // bytes: 1, 2 or 4
    friend bool operator==(const SdoWrite&, const SdoWrite&) = default;
};
std::string to_string(const SdoWrite& w);  // "0x1600:01 = 0x60400010"

// The SDO writes that configure one PDO (std::invalid_argument for more than 8 entries or 64 bits).
std::vector<SdoWrite> pdo_config_writes(const PdoConfig& c);
// The one write that disables PDO n (its default COB-ID with bit 31 set).
SdoWrite pdo_disable_write(PdoDirection d, unsigned n, std::uint8_t node);

}  // namespace vdc::canopen
