// The two ways opening a joint can fail, told apart because a program answers them differently
// (vdc-moduled: exit 2 for the first, 1 for the second).
#pragma once
#include <stdexcept>

namespace vdc::drv {

// The joint URI is wrong: unknown scheme, malformed arguments, a driver not built into this
// program, or a plugin that cannot be loaded or is not one (no entry, another ABI version).
struct JointUriError : std::invalid_argument {
    using std::invalid_argument::invalid_argument;
};

// The URI is fine but its hardware cannot be opened (no simulator segment, the drive does not
// answer).
struct JointOpenError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

}  // namespace vdc::drv
