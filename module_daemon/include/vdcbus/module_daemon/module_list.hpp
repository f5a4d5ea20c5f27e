// Which modules one vdc-moduled process hosts, and the per-module values of its options
// (interface, network namespace, serial, JSON path). Pure: no I/O.
//
// A per-module option is given either once, for every module, with "{K}" standing for the
// module's 1-based index (--netns 'vdc12-k{K}'), or once per module in --module order.
#pragma once
#include <string>
#include <vector>

namespace vdc::moduled {

// "3", "1-12", "1,4,7" (items may be repeated options too) → the indices in the order given.
// Throws std::invalid_argument naming the item, the robot file and the allowed range when an
// item is malformed, outside 1..module_count, or repeated.
std::vector<unsigned> parse_module_list(const std::vector<std::string>& items, unsigned module_count,
                                        const std::string& robot_file);

// Throws std::invalid_argument unless `values` has 0, 1 or `modules` entries.
void check_per_module(const std::string& option, const std::vector<std::string>& values, std::size_t modules);

// `pattern` with every "{K}" replaced by k.
std::string per_module(const std::string& pattern, unsigned k);

// The value for the i-th of `count` hosted modules (module index k): values[i] when one is given
// per module, else per_module(values[0], k). `values` must not be empty.
std::string pick(const std::vector<std::string>& values, std::size_t i, std::size_t count, unsigned k);

}  // namespace vdc::moduled
