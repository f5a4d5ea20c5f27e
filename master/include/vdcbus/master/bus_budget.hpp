// Whether the bus can carry the cycle the master is asked to run, before it starts: the wire
// time of one cycle (protocol/budget.hpp, what vdc-budget prints) against the part of the
// period the master gives the exchanges (its A and C deadlines, MasterOptions). A rate the bus
// cannot carry would only show up later as replies lost in every cycle.
#pragma once
#include <optional>
#include <string>

#include "vdcbus/protocol/budget.hpp"

namespace vdc::master {

// Empty when `modules` at `rate_hz` fit on `bus` with the cycle (A request to the last D) within
// c_share of the period and the A exchange (request and replies) within a_share; otherwise why
// not, with the numbers: the wire times, the time given, the largest module count at this rate
// and the highest rate for this count, and the vdc-budget line that shows it.
std::optional<std::string> bus_cannot_carry(const proto::Bus& bus, proto::Profile profile, std::size_t modules,
                                            double rate_hz, double a_share, double c_share);

// "Ethernet 100 Mbit/s", "CAN FD 1M/5M bit/s", "CAN 500k bit/s" (proto::to_string is the
// vdc-budget --bus spelling).
std::string bus_text(const proto::Bus& bus);

}  // namespace vdc::master
