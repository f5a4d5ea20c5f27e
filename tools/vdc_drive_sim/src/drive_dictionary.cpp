#include "drive_dictionary.hpp"

#include <cmath>

#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cia402_pdo.hpp"
#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/device_pdo.hpp"

namespace vdc::drive_sim {

using namespace canopen;
namespace obj = cia402::obj;

ObjectDictionary make_drive_dictionary(const DriveConfig& c) {
    ObjectDictionary od;
    // CiA 301 communication profile.
    od.add(0x1000, 0, DataType::uint32, Access::ro, cia402::device_type_servo, "device type");
    od.add(0x1001, 0, DataType::uint8, Access::ro, 0, "error register");
    od.add(0x1003, 0, DataType::uint8, Access::rw, 0, "pre-defined error field: number of errors");
    for (std::uint8_t s = 1; s <= 4; ++s) od.add(0x1003, s, DataType::uint32, Access::ro, 0, "pre-defined error field");
    od.add(0x1005, 0, DataType::uint32, Access::ro, cob::sync, "COB-ID SYNC");
    od.add(0x1006, 0, DataType::uint32, Access::rw, 0, "communication cycle period (us)");
    od.add_string(0x1008, 0, Access::constant, "vdc-drive-sim", 32, "manufacturer device name");
    od.add_string(0x1009, 0, Access::constant, "sim", 16, "manufacturer hardware version");
    od.add_string(0x100A, 0, Access::constant, "vdcbus 0.1.0", 16, "manufacturer software version");
    od.add(0x1014, 0, DataType::uint32, Access::ro, cob::emcy(c.node), "COB-ID EMCY");
    od.add(0x1017, 0, DataType::uint16, Access::rw, c.heartbeat_ms, "producer heartbeat time (ms)");
    od.add(0x1018, 0, DataType::uint8, Access::constant, 4, "identity object");
    od.add(0x1018, 1, DataType::uint32, Access::ro, c.vendor_id, "vendor-ID");
    od.add(0x1018, 2, DataType::uint32, Access::ro, c.product_code, "product code");
    od.add(0x1018, 3, DataType::uint32, Access::ro, c.revision, "revision number");
    od.add(0x1018, 4, DataType::uint32, Access::ro, c.serial, "serial number");
    add_pdo_objects(od, c.node);
    // Manufacturer objects.
    od.add(kObjSimulatedFault, 0, DataType::uint16, Access::rw, 0, "simulated fault: EMCY code to raise");
    od.add_string(kObjUserText, 0, Access::rw, "", 48, "user text");
    // CiA 402 drive profile.
    od.add(obj::error_code, 0, DataType::uint16, Access::ro, 0, "error code");
    od.add(obj::controlword, 0, DataType::uint16, Access::rw, 0, "controlword", true);
    od.add(obj::statusword, 0, DataType::uint16, Access::ro, cia402::state_bits(cia402::State::switch_on_disabled),
           "statusword", true);
    od.add(obj::quick_stop_option, 0, DataType::int16, Access::rw, 2, "quick stop option code");
    od.add(obj::modes_of_operation, 0, DataType::int8, Access::rw, 0, "modes of operation", true);
    od.add(obj::modes_display, 0, DataType::int8, Access::ro, 0, "modes of operation display", true);
    od.add(obj::position_actual, 0, DataType::int32, Access::ro, 0, "position actual value", true);
    od.add(obj::velocity_actual, 0, DataType::int32, Access::ro, 0, "velocity actual value", true);
    od.add(obj::target_torque, 0, DataType::int16, Access::rw, 0, "target torque", true);
    od.add(obj::max_torque, 0, DataType::uint16, Access::rw, c.max_torque, "max torque", true);
    od.add(obj::motor_rated_torque, 0, DataType::uint32, Access::ro,
           static_cast<std::uint32_t>(std::lround(c.scaling.rated_torque * 1000.0)), "motor rated torque (mN·m)");
    od.add(obj::torque_actual, 0, DataType::int16, Access::ro, 0, "torque actual value", true);
    od.add(obj::encoder_resolution, 0, DataType::uint8, Access::constant, 2, "position encoder resolution");
    od.add(obj::encoder_resolution, 1, DataType::uint32, Access::ro,
           static_cast<std::uint32_t>(std::lround(c.scaling.counts_per_revolution)), "encoder increments");
    od.add(obj::encoder_resolution, 2, DataType::uint32, Access::ro, 1, "motor revolutions");
    // The gear as a fraction: motor revolutions per shaft revolution, in thousandths.
    od.add(obj::gear_ratio, 0, DataType::uint8, Access::constant, 2, "gear ratio");
    od.add(obj::gear_ratio, 1, DataType::uint32, Access::ro,
           static_cast<std::uint32_t>(std::lround(c.scaling.gear_ratio * 1000.0)), "motor revolutions");
    od.add(obj::gear_ratio, 2, DataType::uint32, Access::ro, 1000, "shaft revolutions");
    od.add(obj::supported_modes, 0, DataType::uint32, Access::ro, cia402::supported_mode_cst, "supported drive modes");
    // Power-on PDO mapping: the project's cyclic synchronous torque set (cia402_pdo.hpp), so the
    // drive can be driven by hand with cansend right after NMT start. A host maps them anyway.
    for (const PdoConfig& p : {cia402::rpdo1_config(c.node), cia402::tpdo1_config(c.node), cia402::tpdo2_config(c.node)}) {
        const std::uint16_t comm = pdo_comm_index(p.direction, p.number);
        const std::uint16_t map = pdo_map_index(p.direction, p.number);
        od.set_default(comm, 1, p.cob_id);
        // RPDOs power on synchronous (type 1, acting at the next SYNC, as cansend users expect);
        // Cia402Joint maps RPDO1 event-driven (255) itself.
        od.set_default(comm, 2, p.direction == PdoDirection::rpdo ? kTransmissionSyncEvery : p.transmission_type);
        for (std::size_t i = 0; i < p.entries.size(); ++i)
            od.set_default(map, static_cast<std::uint8_t>(i + 1), encode_map_entry(p.entries[i]));
        od.set_default(map, 0, static_cast<std::uint32_t>(p.entries.size()));
    }
    return od;
}

}  // namespace vdc::drive_sim
