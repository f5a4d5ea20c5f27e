/* A joint plugin for the adapter's tests (PluginJoint): ARGS choose what the entry does.
 *   ""           a driver that records every call (test_plugin_calls)
 *   abi=N        a driver that says it speaks ABI version N
 *   null=NAME    a driver without the function NAME (read ... destroy)
 *   fail         no driver: VDC_JOINT_PLUGIN_FAILED
 *   badargs      no driver: VDC_JOINT_PLUGIN_BAD_ARGS
 *   module       no driver (FAILED), the message spelling what the entry got of the module */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "vdcbus/drivers/joint_plugin.h"

static char calls[512];

static void record(const char* what) {
    if (strlen(calls) + strlen(what) + 2 < sizeof calls) {
        if (calls[0] != '\0') strcat(calls, ",");
        strcat(calls, what);
    }
}

VDC_JOINT_PLUGIN_EXPORT const char* test_plugin_calls(void) { return calls; }
VDC_JOINT_PLUGIN_EXPORT void test_plugin_reset(void) { calls[0] = '\0'; }

static int t_read(void* c, vdc_joint_reading* out) {
    (void)c;
    record("read");
    out->position = 0.5;
    out->velocity = -0.25;
    out->has_velocity = 1;
    out->sample = 42;
    return 1;
}
static int t_command_torque(void* c, double torque) {
    (void)c;
    char b[48];
    snprintf(b, sizeof b, "command_torque(%g)", torque);
    record(b);
    return torque < 100.0;
}
static int t_enable(void* c) { (void)c; record("enable"); return 1; }
static void t_disable(void* c) { (void)c; record("disable"); }
static void t_set_brake(void* c, int engaged) { (void)c; record(engaged ? "set_brake(1)" : "set_brake(0)"); }
static uint32_t t_faults(void* c) { (void)c; record("faults"); return VDC_JOINT_FAULT_OVER_TEMPERATURE; }
static void t_clear_faults(void* c) { (void)c; record("clear_faults"); }
static void t_destroy(void* c) { record("destroy"); free(c); }

VDC_JOINT_PLUGIN_EXPORT const vdc_joint_driver* vdc_joint_plugin_v1(const char* args, const vdc_joint_module* m,
                                                                    uint32_t host_abi_version,
                                                                    vdc_joint_plugin_error* error) {
    if (strcmp(args, "fail") == 0) {
        error->kind = VDC_JOINT_PLUGIN_FAILED;
        strcpy(error->message, "drive on node 9 does not answer");
        return NULL;
    }
    if (strcmp(args, "badargs") == 0) {
        error->kind = VDC_JOINT_PLUGIN_BAD_ARGS;
        strcpy(error->message, "node: 300 is out of range (allowed: 1..127)");
        return NULL;
    }
    if (strcmp(args, "module") == 0) {
        error->kind = VDC_JOINT_PLUGIN_FAILED;
        snprintf(error->message, sizeof error->message,
                 "K=%u name=%s q=[%g,%g] v=%g tau=%g cpr=%.17g gear=%g offset=%g dir=%d rated=%g host=%u", m->index,
                 m->name, m->position_min, m->position_max, m->velocity_limit, m->torque_limit,
                 m->counts_per_revolution, m->gear_ratio, m->position_offset, m->direction, m->rated_torque,
                 (unsigned)host_abi_version);
        return NULL;
    }
    vdc_joint_driver* d = calloc(1, sizeof *d);
    d->abi_version = VDC_JOINT_PLUGIN_ABI_VERSION;
    d->context = d;
    d->read = t_read;
    d->command_torque = t_command_torque;
    d->enable = t_enable;
    d->disable = t_disable;
    d->set_brake = t_set_brake;
    d->faults = t_faults;
    d->clear_faults = t_clear_faults;
    d->destroy = t_destroy;
    if (strncmp(args, "abi=", 4) == 0) d->abi_version = (uint32_t)strtoul(args + 4, NULL, 10);
    if (strcmp(args, "null=read") == 0) d->read = NULL;
    if (strcmp(args, "null=faults") == 0) d->faults = NULL;
    if (strcmp(args, "null=destroy") == 0) d->destroy = NULL;
    return d;
}
