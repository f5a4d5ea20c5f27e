// The object dictionary of the simulated CiA 402 drive: the CiA 301 communication objects
// (device type, error register and history, identity, heartbeat, EMCY and SYNC COB-IDs, the
// PDO parameters), the CiA 402 objects it maps or reports, and two manufacturer objects
// (0x2000 raise a fault, 0x2001 a free text). docs/canopen.md lists them. At power-on RPDO1,
// TPDO1 and TPDO2 carry the project's torque-mode mapping (cia402_pdo.hpp), TPDO3/4 and
// RPDO2-4 are not valid.
#pragma once
#include "drive_config.hpp"
#include "vdcbus/canopen/object_dictionary.hpp"

namespace vdc::drive_sim {

inline constexpr std::uint16_t kObjSimulatedFault = 0x2000;  // UNSIGNED16 rw: write an EMCY code to raise it
inline constexpr std::uint16_t kObjUserText = 0x2001;        // VISIBLE_STRING rw, up to 48 bytes

canopen::ObjectDictionary make_drive_dictionary(const DriveConfig& c);

}  // namespace vdc::drive_sim
