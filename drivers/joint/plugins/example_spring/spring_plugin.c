/* The example joint plugin (joint_plugin.h, ABI version 1): a simulated mass-spring-damper
 * joint with the behaviour of a drive, for trying the plugin path without hardware:
 *
 *   vdc-moduled ... --joint plugin:libvdc_joint_example.so:inertia=0.01,stiffness=0,damping=0.1
 *
 * Time advances by dt with every torque command the drive accepts (a lock-step model: the
 * module daemon commands once per control period), so a run is exact and repeatable. Power-on:
 * disabled, brake engaged, at q0 and at rest. Faults: a command above torque_limit trips
 * over-current (latched until clear_faults, the drive switches off); |q| beyond travel is the
 * position limit (the drive switches off; it stays set while the joint is out there). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "spring_args.h"
#include "spring_model.h"
#include "vdcbus/drivers/joint_plugin.h"

typedef struct spring_joint {
    vdc_joint_driver driver; /* first: the table the entry returns points at the whole */
    spring_params p;
    spring_state s;
    int enabled;
    int brake;
    uint32_t latched; /* faults kept until clear_faults */
} spring_joint;

static uint32_t present_faults(const spring_joint* j) {
    return j->p.travel > 0.0 && fabs(j->s.q) > j->p.travel ? VDC_JOINT_FAULT_POSITION_LIMIT : 0u;
}

static uint32_t spring_faults(void* c) {
    const spring_joint* j = c;
    return j->latched | present_faults(j);
}

static int spring_read(void* c, vdc_joint_reading* out) {
    const spring_joint* j = c;
    out->position = j->s.q;
    out->velocity = j->s.qd;
    out->has_velocity = 1;
    out->sample = j->s.steps + 1; /* 0 stays "no sample yet" */
    return 1;
}

static int spring_command_torque(void* c, double torque) {
    spring_joint* j = c;
    if (!j->enabled || !isfinite(torque)) return 0;
    if (j->p.torque_limit > 0.0 && fabs(torque) > j->p.torque_limit) {
        j->latched |= VDC_JOINT_FAULT_OVER_CURRENT;
        j->enabled = 0;
        return 0;
    }
    spring_step(&j->p, &j->s, j->brake ? 0.0 : torque, j->brake);
    j->latched |= present_faults(j);
    if (present_faults(j) != 0) j->enabled = 0;
    return 1;
}

static int spring_enable(void* c) {
    spring_joint* j = c;
    if ((spring_faults(j) & ~VDC_JOINT_FAULT_MISSED_COMMAND) != 0) return 0;
    j->enabled = 1;
    return 1;
}

static void spring_disable(void* c) { ((spring_joint*)c)->enabled = 0; }

static void spring_set_brake(void* c, int engaged) { ((spring_joint*)c)->brake = engaged != 0; }

static void spring_clear_faults(void* c) {
    spring_joint* j = c;
    j->latched = present_faults(j);
}

static void spring_destroy(void* c) { free(c); }

VDC_JOINT_PLUGIN_EXPORT const vdc_joint_driver* vdc_joint_plugin_v1(const char* args, const vdc_joint_module* module,
                                                                    uint32_t host_abi_version,
                                                                    vdc_joint_plugin_error* error) {
    (void)module; /* a model needs no drive scaling; a real drive's plugin would read it here */
    (void)host_abi_version;
    spring_params p;
    if (spring_parse_args(args != NULL ? args : "", &p, error->message, sizeof error->message) != 0) {
        error->kind = VDC_JOINT_PLUGIN_BAD_ARGS;
        return NULL;
    }
    spring_joint* j = calloc(1, sizeof *j);
    if (j == NULL) {
        error->kind = VDC_JOINT_PLUGIN_FAILED;
        strcpy(error->message, "out of memory");
        return NULL;
    }
    j->p = p;
    j->s.q = p.q0;
    j->brake = 1;
    j->driver.abi_version = VDC_JOINT_PLUGIN_ABI_VERSION;
    j->driver.context = j;
    j->driver.read = spring_read;
    j->driver.command_torque = spring_command_torque;
    j->driver.enable = spring_enable;
    j->driver.disable = spring_disable;
    j->driver.set_brake = spring_set_brake;
    j->driver.faults = spring_faults;
    j->driver.clear_faults = spring_clear_faults;
    j->driver.destroy = spring_destroy;
    return &j->driver;
}
