// vdc-dump's display filter (--type, --address): which decoded messages are printed. A message
// is shown when its type is one of --type and it concerns one of --address: its header
// address (the destination of a master's message, the sender of a module's), or, for the
// cyclic messages that address several modules (A_REQUEST, B, D), one of them; only
// the selected modules' packages are then printed. With either option, frames without a vdc
// type (other traffic, undecodable messages, CAN segment errors) are not shown. Pure.
#pragma once
#include <cstdint>
#include <set>

#include "frame.hpp"

namespace vdc::dump {

struct DisplayFilter {
    std::set<proto::MsgType> types;     // empty: every type
    std::set<std::uint8_t> addresses;   // empty: every address
    bool active() const { return !types.empty() || !addresses.empty(); }
    // Whether `f` is shown; drops the packages of modules not selected.
    bool keep(DecodedFrame& f) const;
};

}  // namespace vdc::dump
