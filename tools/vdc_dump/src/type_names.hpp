// The message types by name, in one table (type_names.cpp) that vdc-dump (printing, --type)
// and vdc-replay (--type) share: its printed name ("A_REPLY"), the name an option takes
// ("a_reply", any case) and whether the master sends it. A new message type is one line there.
// Pure.
#pragma once
#include <optional>
#include <set>
#include <string>
#include <string_view>

#include "vdcbus/protocol/message.hpp"

namespace vdc::dump {

struct TypeName {
    proto::MsgType type;
    const char* name;  // as printed: "A_REQUEST"
    bool from_master;  // master -> module(s): its header status carries the master's state
};

// The table's entry of `t`; nullopt for a type that is not in it.
std::optional<TypeName> find_type(proto::MsgType t);
// "a_request, a_reply, b, ...", then the groups "master" and "module": for error messages and --help.
std::string type_option_names();

// A comma-separated list of option names (case-insensitive), "master" (every type the master
// sends) and "module" (every type a module sends) included. Throws std::invalid_argument
// naming the bad item and the allowed names.
std::set<proto::MsgType> parse_type_list(std::string_view list);

}  // namespace vdc::dump
