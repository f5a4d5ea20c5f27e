#include "type_names.hpp"

#include <algorithm>
#include <cctype>
#include <iterator>
#include <stdexcept>

namespace vdc::dump {
namespace {

using proto::MsgType;

// Add a message type here: vdc-dump prints it by name and both tools' --type accept it.
constexpr TypeName kTypes[] = {
    {MsgType::a_request, "A_REQUEST", true},
    {MsgType::a_reply, "A_REPLY", false},
    {MsgType::b, "B", true},
    {MsgType::c_reply, "C_REPLY", false},
    {MsgType::d, "D", true},
    {MsgType::discovery_request, "DISCOVERY_REQUEST", true},
    {MsgType::discovery_reply, "DISCOVERY_REPLY", false},
    {MsgType::descriptor_read_request, "DESCRIPTOR_READ_REQUEST", true},
    {MsgType::descriptor_read_reply, "DESCRIPTOR_READ_REPLY", false},
    {MsgType::configure, "CONFIGURE", true},
    {MsgType::state_command, "STATE_COMMAND", true},
    {MsgType::status_report, "STATUS_REPORT", false},
    {MsgType::diagnostics_request, "DIAGNOSTICS_REQUEST", true},
    {MsgType::diagnostics_reply, "DIAGNOSTICS_REPLY", false},
};

std::string lower(std::string_view s) {
    std::string o;
    std::transform(s.begin(), s.end(), std::back_inserter(o),
                   [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); });
    return o;
}

std::string trim(std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return std::string(s);
}

}  // namespace

std::optional<TypeName> find_type(proto::MsgType t) {
    for (const TypeName& e : kTypes)
        if (e.type == t) return e;
    return std::nullopt;
}

std::string type_option_names() {
    std::string s;
    for (const TypeName& e : kTypes) s += lower(e.name) + ", ";
    return s + "master, module";
}

std::set<proto::MsgType> parse_type_list(std::string_view list) {
    std::set<proto::MsgType> out;
    std::size_t at = 0;
    while (at <= list.size()) {
        std::size_t end = list.find(',', at);
        if (end == std::string_view::npos) end = list.size();
        const std::string item = lower(trim(list.substr(at, end - at)));
        bool found = false;
        for (const TypeName& e : kTypes) {
            if (item == lower(e.name) || (item == "master" && e.from_master) || (item == "module" && !e.from_master)) {
                out.insert(e.type);
                found = true;
            }
        }
        if (!found)
            throw std::invalid_argument("'" + item + "' is not a message type (allowed: " + type_option_names() + ")");
        at = end + 1;
    }
    return out;
}

}  // namespace vdc::dump
