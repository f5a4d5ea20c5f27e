/* The joint driver plugin ABI, version 1: a shared library that drives one joint for
 * vdc-moduled (`--joint plugin:PATH.so[:ARGS]`, docs/hardware.md). Plain C, so a plugin can be
 * written in any language and built with any compiler of the platform's C ABI.
 *
 * The library exports one function, vdc_joint_plugin_v1 (type vdc_joint_plugin_entry_v1). The
 * daemon calls it once per module, in its main thread, before the real-time thread starts; it
 * returns a driver: a context pointer and the functions below, which carry the contract of
 * vdc::drv::JointHardware (drivers/joint/include/vdcbus/drivers/joint_hardware.hpp):
 *   - non-blocking: every call returns at once (queue bus transactions, report their results
 *     through the next read/faults);
 *   - no allocation, no lock a slower thread can hold, no system call that can sleep, after the
 *     entry returned: they are called from the real-time cycle;
 *   - SI units at the joint, after the gear: rad, rad/s, N·m (the module's drive scaling, in
 *     vdc_joint_module, says how the drive's counts and motor torque map to them);
 *   - one driver is used by one thread at a time; drivers of different modules may be used
 *     from different threads.
 * The daemon calls disable and set_brake(1) before destroy; after destroy it calls nothing of
 * that driver again and may dlclose the library.
 *
 * Versions: abi_version is the first member of vdc_joint_driver in every version. A plugin
 * sets it to the VDC_JOINT_PLUGIN_ABI_VERSION of the header it was built with; the daemon
 * refuses a driver of another version (naming both) without calling any of its functions.
 * A change that breaks this layout raises the version; a new entry name (vdc_joint_plugin_v2)
 * marks a new generation of the entry's parameters.
 */
#ifndef VDCBUS_DRIVERS_JOINT_PLUGIN_H
#define VDCBUS_DRIVERS_JOINT_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define VDC_JOINT_PLUGIN_ABI_VERSION 1u
#define VDC_JOINT_PLUGIN_ENTRY "vdc_joint_plugin_v1"

/* The fault bits of vdc::drv::fault (joint_hardware.hpp), OR-ed together; 0 = healthy. */
#define VDC_JOINT_FAULT_ENCODER 0x01u          /* position reading invalid or lost */
#define VDC_JOINT_FAULT_OVER_CURRENT 0x02u     /* current/torque limit tripped */
#define VDC_JOINT_FAULT_OVER_TEMPERATURE 0x04u
#define VDC_JOINT_FAULT_POSITION_LIMIT 0x08u   /* end switch / hardware travel limit */
#define VDC_JOINT_FAULT_COMMUNICATION 0x10u    /* link to the amplifier lost */
#define VDC_JOINT_FAULT_MISSED_COMMAND 0x20u   /* a report, not a condition: zero was applied once */
#define VDC_JOINT_FAULT_DRIVE_INTERNAL 0x40u   /* anything else the amplifier reports */

/* What the daemon knows of the module whose joint this is (its entry of the robot file). Valid
 * during the entry's call only: copy what the driver keeps. */
typedef struct vdc_joint_module {
    unsigned index;          /* K: 1-based index of the module in the robot file */
    const char* name;        /* the module's name */
    double position_min;     /* limits.position, rad */
    double position_max;
    double velocity_limit;   /* limits.velocity, rad/s */
    double torque_limit;     /* limits.torque, N·m at the joint */
    /* drive.scaling (docs/robot-file.md): q = direction·2π·counts/(counts_per_revolution·gear_ratio)
     * + position_offset, motor torque = direction·τ/gear_ratio. */
    double counts_per_revolution;  /* 0: not given */
    double gear_ratio;
    double position_offset;        /* rad */
    int direction;                 /* +1 or -1 */
    double rated_torque;           /* N·m at the motor, 0: not given */
} vdc_joint_module;

/* One sample of the joint's sensors (vdc::drv::JointReading). */
typedef struct vdc_joint_reading {
    double position;    /* rad */
    double velocity;    /* rad/s; meaningful only when has_velocity */
    int has_velocity;   /* 0: the daemon differentiates the position itself */
    uint64_t sample;    /* increases with every new sample the hardware produced */
} vdc_joint_reading;

/* A driver instance. The plugin owns it (and the context); destroy frees both. */
typedef struct vdc_joint_driver {
    uint32_t abi_version;  /* VDC_JOINT_PLUGIN_ABI_VERSION the plugin was built with */
    void* context;         /* passed to every function below */
    /* Latest sample into *out: 1; no valid sample (see faults): 0, *out unchanged. */
    int (*read)(void* context, vdc_joint_reading* out);
    /* Torque (N·m at the joint) to apply until the next command; applied only while enabled
     * with the brake released, else zero. 0: refused (not enabled, faulted, unreachable). */
    int (*command_torque)(void* context, double torque);
    /* Power the amplifier. 0: refused (a fault other than MISSED_COMMAND is latched, or the
     * hardware is unreachable). */
    int (*enable)(void* context);
    /* Torque off at once; never refused. */
    void (*disable)(void* context);
    /* engaged != 0: the joint is held mechanically and the drive applies no torque. */
    void (*set_brake)(void* context, int engaged);
    /* VDC_JOINT_FAULT_* bits now set. */
    uint32_t (*faults)(void* context);
    /* Acknowledge latched faults; those whose cause persists stay set. */
    void (*clear_faults)(void* context);
    /* Free the context and this struct. */
    void (*destroy)(void* context);
} vdc_joint_driver;

/* Why the entry returned no driver. */
#define VDC_JOINT_PLUGIN_BAD_ARGS 1  /* ARGS malformed or out of range: vdc-moduled exits 2 */
#define VDC_JOINT_PLUGIN_FAILED 2    /* the hardware cannot be opened: vdc-moduled exits 1 */

typedef struct vdc_joint_plugin_error {
    int kind;           /* VDC_JOINT_PLUGIN_BAD_ARGS or VDC_JOINT_PLUGIN_FAILED */
    char message[256];  /* one line, NUL-terminated: what is wrong and what is allowed */
} vdc_joint_plugin_error;

/* The entry. args: the text after the library path's ':' ("" when none is given); module:
 * the module's descriptor values; host_abi_version: the daemon's VDC_JOINT_PLUGIN_ABI_VERSION
 * (a plugin may refuse a host it does not know). Returns the driver, or NULL with *error set. */
typedef const vdc_joint_driver* (*vdc_joint_plugin_entry_v1)(const char* args, const vdc_joint_module* module,
                                                              uint32_t host_abi_version,
                                                              vdc_joint_plugin_error* error);

#if defined(__GNUC__)
#define VDC_JOINT_PLUGIN_EXPORT __attribute__((visibility("default")))
#else
#define VDC_JOINT_PLUGIN_EXPORT
#endif

/* What a plugin defines (declared here so the compiler checks its signature). */
VDC_JOINT_PLUGIN_EXPORT const vdc_joint_driver* vdc_joint_plugin_v1(const char* args, const vdc_joint_module* module,
                                                                    uint32_t host_abi_version,
                                                                    vdc_joint_plugin_error* error);

#ifdef __cplusplus
}
#endif

#endif
