// JointHardware over a driver plugin: a shared library with the C ABI of joint_plugin.h,
// loaded with dlopen. All loading and checking happens in the constructor; afterwards every
// call is one indirect call into the plugin, with nothing added (no allocation, no lock).
#pragma once
#include <string>

#include "vdcbus/drivers/joint_hardware.hpp"
#include "vdcbus/drivers/joint_plugin.h"

namespace vdc::drv {

class PluginJoint final : public JointHardware {
public:
    // dlopen(path) (a name without '/' is searched as dlopen searches: LD_LIBRARY_PATH, the
    // program's RUNPATH, the system's directories), dlsym(VDC_JOINT_PLUGIN_ENTRY), the entry
    // called with `args` and `module`. Throws JointUriError naming the path for a library that
    // cannot be loaded (with dlerror()), has no entry, returns a driver of another ABI version
    // (both versions named) or one with a missing function, or refuses `args`; JointOpenError
    // when the plugin cannot open its hardware.
    PluginJoint(const std::string& path, const std::string& args, const vdc_joint_module& module);
    ~PluginJoint() override;  // disable, brake engaged, destroy, dlclose
    PluginJoint(const PluginJoint&) = delete;
    PluginJoint& operator=(const PluginJoint&) = delete;

    bool read(JointReading& out) noexcept override;
    bool command_torque(double torque) noexcept override;
    bool enable() noexcept override;
    void disable() noexcept override;
    void set_brake(bool engaged) noexcept override;
    FaultBits faults() const noexcept override;
    void clear_faults() noexcept override;

    const std::string& path() const noexcept { return path_; }

private:
    std::string path_;
    void* library_ = nullptr;
    vdc_joint_driver d_{};  // a copy of the plugin's table: one indirection less per call
};

}  // namespace vdc::drv
