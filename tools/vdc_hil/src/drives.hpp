// vdc-hil --drives cia402: every joint behind a simulated CiA 402 drive. Per module K a vcan
// bus vdc<pid>c<K> in the root namespace (where the shared module host opens its joints), a
// vdc-drive-sim on it as node kDriveNode backed by joint K of the virtual arm's segment, and
// the module host's joint URI cia402:vdc<pid>c{K}:kDriveNode (docs/hil.md, docs/canopen.md).
#pragma once
#include <sys/types.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "process.hpp"
#include "vdcbus/core/module_descriptor.hpp"

namespace vdc::hil {

inline constexpr int kDriveNode = 5;

// The scaling a module's drive gets. The robot file's drive.scaling wherever it gives a value;
// gear, offset and direction default as the joint driver defaults them (1, 0, +1), so both ends
// agree. What the file leaves to the drive (Cia402Joint then reads 0x608F and 0x6076) is:
// 2^20 increments per revolution (a 20-bit encoder) and a rated torque of limits.torque / (3 ×
// gear), so the per-mille command 0x6071 spans the joint's torque limit with 3000 steps and
// 0x6072 = 3300 ‰ leaves 10 % above it.
struct DriveScalingUsed {
    double counts_per_revolution = 0, gear_ratio = 1, position_offset = 0, rated_torque = 0;
    int direction = 1;
    unsigned max_torque_per_mille = 3300;
    double torque_step_nm() const { return rated_torque * gear_ratio * 1e-3; }   // one per mille at the joint
    double position_step_rad() const;                                           // one increment at the joint
};
DriveScalingUsed drive_scaling_for(const ModuleDescriptor& m);

// Throws std::runtime_error (what failed, and to run it in User-Mode Linux) unless this kernel
// can make a vcan link: a probe link of the run's scheme is created and deleted. `option` is
// what asked for it (--drives cia402, --bus can).
void check_vcan_available(pid_t owner, const std::string& option);
// A vcan link of this run, up with `mtu` (16 classic, 72 CAN FD); throws naming the command.
void add_vcan(const std::string& link, int mtu);

struct DriveOptions {
    pid_t owner = 0;
    std::string segment;    // the arm's shm name
    std::string drive_sim;  // path of vdc-drive-sim
    std::string work_dir;   // drive-K.json/.log/.out
    int cpu = -1;           // taskset; -1 none
    int priority = 0;       // chrt -f; 0 none
};

class Drives {
public:
    Drives(DriveOptions o, const std::vector<ModuleDescriptor>& modules);
    ~Drives();  // stop(): nothing outlives the run
    Drives(const Drives&) = delete;
    Drives& operator=(const Drives&) = delete;

    // Creates the vcans, starts the drive sims and waits for every boot-up; throws naming what
    // failed (what was made so far is removed by stop()).
    void start();
    // The --joint URI for the module host ({K} is its module index).
    std::string joint_uri() const;
    // The first drive sim that ended on its own, as a failure text.
    std::optional<std::string> exited();
    // SIGTERM to the drive sims (they write their JSON), then the vcans deleted. Idempotent;
    // returns the problems met.
    std::vector<std::string> stop();
    // Per module: the drive sim's JSON, its exit and the scaling it was given.
    nlohmann::json report() const;

private:
    std::string file(int k, const char* ext) const;

    DriveOptions o_;
    std::vector<DriveScalingUsed> scaling_;
    std::vector<std::string> links_;  // created, not yet deleted
    std::vector<std::unique_ptr<Child>> sims_;
    std::vector<std::optional<ExitStatus>> exits_;
    std::vector<std::string> problems_;
};

}  // namespace vdc::hil
