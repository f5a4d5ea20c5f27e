#include "vdcbus/canopen/device_pdo.hpp"

#include "vdcbus/canopen/cob_id.hpp"

namespace vdc::canopen {

namespace {

struct PdoObject {
    bool is_pdo = false;
    bool mapping = false;  // else communication parameter
    PdoDirection direction = PdoDirection::rpdo;
    unsigned number = 0;
};

PdoObject classify(std::uint16_t index) noexcept {
    if (index >= 0x1400 && index <= 0x1403) return {true, false, PdoDirection::rpdo, index - 0x1400u + 1};
    if (index >= 0x1600 && index <= 0x1603) return {true, true, PdoDirection::rpdo, index - 0x1600u + 1};
    if (index >= 0x1800 && index <= 0x1803) return {true, false, PdoDirection::tpdo, index - 0x1800u + 1};
    if (index >= 0x1A00 && index <= 0x1A03) return {true, true, PdoDirection::tpdo, index - 0x1A00u + 1};
    return {};
}

AbortCode check_entry(const ObjectDictionary& od, PdoDirection d, std::uint32_t raw) noexcept {
    if (raw == 0) return abort_code::none;  // an empty entry
    const PdoMapEntry m = decode_map_entry(raw);
    const ObjectEntry* e = od.find(m.index, m.sub);
    if (!e) return od.has_index(m.index) ? abort_code::no_sub_index : abort_code::no_object;
    const bool direction_ok = d == PdoDirection::rpdo ? writable(e->access) : readable(e->access);
    if (!e->pdo_mappable || !direction_ok || fixed_size(e->type) == 0 || m.bits != 8 * e->capacity)
        return abort_code::not_mappable;
    return abort_code::none;
}

}  // namespace

void add_pdo_objects(ObjectDictionary& od, std::uint8_t node) {
    static const char* rpdo_comm_names[] = {"RPDO1 communication", "RPDO2 communication", "RPDO3 communication",
                                            "RPDO4 communication"};
    static const char* tpdo_comm_names[] = {"TPDO1 communication", "TPDO2 communication", "TPDO3 communication",
                                            "TPDO4 communication"};
    static const char* rpdo_map_names[] = {"RPDO1 mapping", "RPDO2 mapping", "RPDO3 mapping", "RPDO4 mapping"};
    static const char* tpdo_map_names[] = {"TPDO1 mapping", "TPDO2 mapping", "TPDO3 mapping", "TPDO4 mapping"};
    for (unsigned n = 1; n <= 4; ++n) {
        const std::uint32_t invalid = n == 1 ? 0 : cob::pdo_invalid;
        for (const PdoDirection d : {PdoDirection::rpdo, PdoDirection::tpdo}) {
            const bool r = d == PdoDirection::rpdo;
            const char* cn = r ? rpdo_comm_names[n - 1] : tpdo_comm_names[n - 1];
            const char* mn = r ? rpdo_map_names[n - 1] : tpdo_map_names[n - 1];
            const std::uint16_t comm = pdo_comm_index(d, n);
            const std::uint16_t map = pdo_map_index(d, n);
            const std::uint32_t id = (r ? cob::rpdo(n, node) : cob::tpdo(n, node)) | invalid;
            od.add(comm, 0, DataType::uint8, Access::constant, 2, cn);
            od.add(comm, 1, DataType::uint32, Access::rw, id, cn);
            od.add(comm, 2, DataType::uint8, Access::rw, kTransmissionSyncEvery, cn);
            od.add(map, 0, DataType::uint8, Access::rw, 0, mn);
            for (std::uint8_t s = 1; s <= kMaxPdoEntries; ++s) od.add(map, s, DataType::uint32, Access::rw, 0, mn);
        }
    }
}

AbortCode check_pdo_parameter(const ObjectDictionary& od, const ObjectEntry& target, std::span<const std::uint8_t> data) {
    const PdoObject p = classify(target.index);
    if (!p.is_pdo || (target.sub == 0 && !p.mapping)) return abort_code::none;
    const std::uint32_t v = get_le(data);
    const std::uint16_t comm = pdo_comm_index(p.direction, p.number);
    const std::uint16_t map = pdo_map_index(p.direction, p.number);
    const bool valid_now = (od.get(comm, 1) & cob::pdo_invalid) == 0;
    if (!p.mapping) {
        if (target.sub == 1) {
            if (v & cob::pdo_extended) return abort_code::invalid_value;
            const bool valid_new = (v & cob::pdo_invalid) == 0;
            const std::uint32_t id_now = od.get(comm, 1) & 0x7FF;
            if (valid_now && valid_new && (v & 0x7FF) != id_now) return abort_code::invalid_value;
            if (valid_new && (v & 0x7FF) == 0) return abort_code::invalid_value;
        } else if (target.sub == 2) {
            // 1..240 and 0: synchronous; 254/255: event-driven, for RPDOs only (this device
            // sends its TPDOs at SYNCs alone).
            const bool event_rpdo = p.direction == PdoDirection::rpdo && v >= kTransmissionEventDrivenMin && v <= 255;
            if (v > 240 && !event_rpdo) return abort_code::invalid_value;
        }
        return abort_code::none;
    }
    if (target.sub == 0) {
        if (valid_now) return abort_code::device_state;
        if (v > kMaxPdoEntries) return abort_code::value_too_high;
        unsigned bits = 0;
        for (std::uint8_t s = 1; s <= v; ++s) {
            const std::uint32_t raw = od.get(map, s);
            if (const AbortCode c = check_entry(od, p.direction, raw); c != abort_code::none) return c;
            bits += decode_map_entry(raw).bits;
        }
        return bits > kMaxPdoBits ? abort_code::pdo_length : abort_code::none;
    }
    if (od.get(map, 0) != 0) return abort_code::device_state;
    return check_entry(od, p.direction, v);
}

bool pdo_valid(const ObjectDictionary& od, PdoDirection d, unsigned n) noexcept {
    return (od.get(pdo_comm_index(d, n), 1) & cob::pdo_invalid) == 0;
}

std::uint8_t transmission_type(const ObjectDictionary& od, PdoDirection d, unsigned n) noexcept {
    return static_cast<std::uint8_t>(od.get(pdo_comm_index(d, n), 2));
}

std::optional<Frame> pack_tpdo(const ObjectDictionary& od, unsigned n) {
    const std::uint16_t comm = pdo_comm_index(PdoDirection::tpdo, n);
    const std::uint16_t map = pdo_map_index(PdoDirection::tpdo, n);
    const std::uint32_t id = od.get(comm, 1);
    const std::uint32_t count = od.get(map, 0);
    if ((id & cob::pdo_invalid) != 0 || count == 0) return std::nullopt;
    Frame f;
    f.id = id & 0x7FF;
    for (std::uint8_t s = 1; s <= count; ++s) {
        const PdoMapEntry m = decode_map_entry(od.get(map, s));
        const ObjectEntry* e = od.find(m.index, m.sub);
        if (!e) continue;  // an empty entry
        for (std::size_t i = 0; i < e->capacity && f.len < kFrameData; ++i) f.data[f.len++] = e->value[i];
    }
    return f;
}

RpdoResult unpack_rpdo(ObjectDictionary& od, const Frame& f) {
    RpdoResult r;
    for (unsigned n = 1; n <= 4; ++n) {
        const std::uint32_t id = od.get(pdo_comm_index(PdoDirection::rpdo, n), 1);
        if ((id & cob::pdo_invalid) != 0 || (id & 0x7FF) != f.id) continue;
        r.pdo = n;
        const std::uint16_t map = pdo_map_index(PdoDirection::rpdo, n);
        const std::uint32_t count = od.get(map, 0);
        std::size_t bytes = 0;
        for (std::uint8_t s = 1; s <= count; ++s) bytes += decode_map_entry(od.get(map, s)).bits / 8;
        if (f.len < bytes) {
            r.length_error = true;
            return r;
        }
        std::size_t at = 0;
        for (std::uint8_t s = 1; s <= count; ++s) {
            const PdoMapEntry m = decode_map_entry(od.get(map, s));
            ObjectEntry* e = od.find(m.index, m.sub);
            const std::size_t nb = m.bits / 8;
            if (e) {
                const AbortCode c = od.write_entry(*e, {&f.data[at], nb});
                if (c != abort_code::none) r.refused = c;
            }
            at += nb;
        }
        return r;
    }
    return r;
}

}  // namespace vdc::canopen
