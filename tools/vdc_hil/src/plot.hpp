// --plot: a gnuplot multiplot (PNG) of the master's per-cycle CSV log: q and q_des per joint,
// the tracking error q_d - q, and the histogram of the communication time.
#pragma once
#include <string>

namespace vdc::hil {

// The gnuplot script for `csv` (the master's log: columns cycle,t_s,q_1..,q_des_1..,tau_1..,
// comm_us,...) → `png`. Throws std::runtime_error if the header lacks a column it needs.
std::string plot_script(const std::string& csv, const std::string& png, const std::string& title);

// Writes the script next to the log, runs gnuplot, checks the PNG is there and non-empty.
// Throws std::runtime_error saying what failed.
void write_plot(const std::string& csv, const std::string& png, const std::string& title,
                const std::string& script_path);

}  // namespace vdc::hil
