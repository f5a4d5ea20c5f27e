#include "vdcbus/core/types.hpp"
