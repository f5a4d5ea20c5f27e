// COB-IDs of the CiA 301 predefined connection set: function code in bits 7..10, node id in
// bits 0..6. A node id is 1..127; 0 addresses every node in an NMT command.
#pragma once
#include <cstdint>

namespace vdc::canopen {

inline constexpr std::uint8_t kMaxNodeId = 127;
constexpr bool valid_node_id(unsigned node) noexcept { return node >= 1 && node <= kMaxNodeId; }

namespace cob {
inline constexpr std::uint32_t nmt = 0x000;
inline constexpr std::uint32_t sync = 0x080;
inline constexpr std::uint32_t emcy_base = 0x080;       // + node
inline constexpr std::uint32_t tpdo_base[4] = {0x180, 0x280, 0x380, 0x480};  // + node
inline constexpr std::uint32_t rpdo_base[4] = {0x200, 0x300, 0x400, 0x500};  // + node
inline constexpr std::uint32_t sdo_tx_base = 0x580;     // server → client, + node
inline constexpr std::uint32_t sdo_rx_base = 0x600;     // client → server, + node
inline constexpr std::uint32_t heartbeat_base = 0x700;  // + node (boot-up and heartbeat)

constexpr std::uint32_t emcy(std::uint8_t node) noexcept { return emcy_base + node; }
// n = 1..4
constexpr std::uint32_t tpdo(unsigned n, std::uint8_t node) noexcept { return tpdo_base[n - 1] + node; }
constexpr std::uint32_t rpdo(unsigned n, std::uint8_t node) noexcept { return rpdo_base[n - 1] + node; }
constexpr std::uint32_t sdo_tx(std::uint8_t node) noexcept { return sdo_tx_base + node; }
constexpr std::uint32_t sdo_rx(std::uint8_t node) noexcept { return sdo_rx_base + node; }
constexpr std::uint32_t heartbeat(std::uint8_t node) noexcept { return heartbeat_base + node; }

// The COB-ID of a PDO communication parameter (sub-index 1): bit 31 = PDO not valid, bit 30 =
// no RTR allowed, bit 29 = 29-bit identifier.
inline constexpr std::uint32_t pdo_invalid = 1u << 31;
inline constexpr std::uint32_t pdo_no_rtr = 1u << 30;
inline constexpr std::uint32_t pdo_extended = 1u << 29;
}  // namespace cob

// What a received identifier is, seen from a node or a master (for logs and dispatch).
enum class CobFunction : std::uint8_t { nmt, sync, emcy, tpdo, rpdo, sdo_tx, sdo_rx, heartbeat, other };
struct CobInfo {
    CobFunction function = CobFunction::other;
    std::uint8_t node = 0;  // 0 for NMT and SYNC
    std::uint8_t pdo = 0;   // 1..4 for PDOs
};
constexpr CobInfo classify_cob_id(std::uint32_t id) noexcept {
    if (id == cob::nmt) return {CobFunction::nmt, 0, 0};
    if (id == cob::sync) return {CobFunction::sync, 0, 0};
    const auto node = static_cast<std::uint8_t>(id & 0x7F);
    if (node == 0 || id > 0x7FF) return {};
    switch (id & 0x780) {
        case 0x080: return {CobFunction::emcy, node, 0};
        case 0x180: return {CobFunction::tpdo, node, 1};
        case 0x280: return {CobFunction::tpdo, node, 2};
        case 0x380: return {CobFunction::tpdo, node, 3};
        case 0x480: return {CobFunction::tpdo, node, 4};
        case 0x200: return {CobFunction::rpdo, node, 1};
        case 0x300: return {CobFunction::rpdo, node, 2};
        case 0x400: return {CobFunction::rpdo, node, 3};
        case 0x500: return {CobFunction::rpdo, node, 4};
        case 0x580: return {CobFunction::sdo_tx, node, 0};
        case 0x600: return {CobFunction::sdo_rx, node, 0};
        case 0x700: return {CobFunction::heartbeat, node, 0};
        default: return {};
    }
}

}  // namespace vdc::canopen
