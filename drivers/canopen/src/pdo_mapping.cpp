#include "vdcbus/canopen/pdo_mapping.hpp"

#include <cstdio>
#include <stdexcept>

#include "vdcbus/canopen/cob_id.hpp"

namespace vdc::canopen {

std::string to_string(const SdoWrite& w) {
    char s[48];
    std::snprintf(s, sizeof s, "0x%04X:%02X = 0x%0*X", w.index, w.sub, 2 * w.size, w.value);
    return s;
}

std::vector<SdoWrite> pdo_config_writes(const PdoConfig& c) {
    if (c.number < 1 || c.number > 4) throw std::invalid_argument("PDO number must be 1..4");
    if (c.entries.size() > kMaxPdoEntries) throw std::invalid_argument("a PDO maps at most 8 objects");
    unsigned bits = 0;
    for (const auto& e : c.entries) bits += e.bits;
    if (bits > kMaxPdoBits) throw std::invalid_argument("a PDO carries at most 64 bits");
    const std::uint16_t comm = pdo_comm_index(c.direction, c.number);
    const std::uint16_t map = pdo_map_index(c.direction, c.number);
    std::vector<SdoWrite> w;
    w.push_back({comm, 1, c.cob_id | cob::pdo_invalid, 4});
    w.push_back({comm, 2, c.transmission_type, 1});
    w.push_back({map, 0, 0, 1});
    for (std::size_t i = 0; i < c.entries.size(); ++i)
        w.push_back({map, static_cast<std::uint8_t>(i + 1), encode_map_entry(c.entries[i]), 4});
    w.push_back({map, 0, static_cast<std::uint32_t>(c.entries.size()), 1});
    w.push_back({comm, 1, c.cob_id, 4});
    return w;
}

SdoWrite pdo_disable_write(PdoDirection d, unsigned n, std::uint8_t node) {
    const std::uint32_t id = d == PdoDirection::rpdo ? cob::rpdo(n, node) : cob::tpdo(n, node);
    return {pdo_comm_index(d, n), 1, id | cob::pdo_invalid, 4};
}

}  // namespace vdc::canopen
