/* ARGS of the example plugin: "key=value,key=value" with the keys of spring_params (inertia,
 * stiffness, damping, dt, q0, torque_limit, travel), each at most once, no spaces; "" keeps
 * every default. Pure. */
#ifndef VDC_EXAMPLE_SPRING_ARGS_H
#define VDC_EXAMPLE_SPRING_ARGS_H

#include <stddef.h>

#include "spring_model.h"

/* 0: *p holds the defaults overridden by args. -1: *p is unspecified and `error` (n bytes)
 * says which item is wrong and what is allowed. */
int spring_parse_args(const char* args, spring_params* p, char* error, size_t n);

#endif
