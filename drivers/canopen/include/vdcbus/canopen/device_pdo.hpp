// The device side of PDOs over its object dictionary: the communication and mapping objects of
// RPDO 1..4 and TPDO 1..4, the checks a write to them must pass, packing a TPDO from the
// objects it maps, and storing a received RPDO into them. Only whole objects of 1, 2 or 4 bytes
// are mapped (no bit-level mapping).
#pragma once
#include <cstdint>
#include <optional>
#include <span>

#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/object_dictionary.hpp"
#include "vdcbus/canopen/pdo_mapping.hpp"

namespace vdc::canopen {

// 0x1400-0x1403, 0x1600-0x1603, 0x1800-0x1803, 0x1A00-0x1A03 with the predefined connection
// set's COB-IDs: PDO 1 valid, 2..4 not valid (bit 31); transmission type 1; mappings empty.
void add_pdo_objects(ObjectDictionary& od, std::uint8_t node);

// For the device's write hook: the checks of a write to a PDO parameter object, abort code or 0
// (0 also for objects that are not PDO parameters):
//   COB-ID: a valid PDO's identifier cannot change (invalid_value); 29-bit ids are refused;
//   transmission type: 0..240 (synchronous);
//   mapping count: only while the PDO is not valid (device_state), at most 8 (value_too_high),
//     the entries must fit 64 bits (pdo_length);
//   mapping entry: only while the count is 0 (device_state); the object must exist (no_object),
//     be mappable in this direction with its own length (not_mappable).
AbortCode check_pdo_parameter(const ObjectDictionary& od, const ObjectEntry& target, std::span<const std::uint8_t> data);

// TPDO n (1..4) packed from its mapping; nullopt when it is not valid or maps nothing.
std::optional<Frame> pack_tpdo(const ObjectDictionary& od, unsigned n);
std::uint8_t transmission_type(const ObjectDictionary& od, PdoDirection d, unsigned n) noexcept;
bool pdo_valid(const ObjectDictionary& od, PdoDirection d, unsigned n) noexcept;

struct RpdoResult {
    unsigned pdo = 0;           // 1..4; 0: the frame is no valid RPDO of this device
    bool length_error = false;  // shorter than its mapping (CiA 301: not processed, EMCY 0x8210)
    AbortCode refused = 0;      // the write hook refused a mapped value (not stored)
};
// A received frame: if it is a valid RPDO, store its mapped objects (through the write hook).
RpdoResult unpack_rpdo(ObjectDictionary& od, const Frame& f);

}  // namespace vdc::canopen
