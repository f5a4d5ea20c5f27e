#include "attacks.hpp"

#include <sstream>
#include <stdexcept>

namespace vdc::rogue {

std::string_view to_string(Attack a) noexcept { return kAttackNames[static_cast<std::size_t>(a)]; }

std::optional<Attack> parse_attack(std::string_view name) noexcept {
    for (std::size_t i = 0; i < kAttackKinds; ++i)
        if (kAttackNames[i] == name) return static_cast<Attack>(i);
    return std::nullopt;
}

std::vector<Attack> parse_attack_list(const std::string& list, bool have_replay_file) {
    std::vector<Attack> out;
    std::istringstream in(list);
    std::string word;
    auto add = [&](Attack a) {
        for (Attack b : out)
            if (b == a) return;
        out.push_back(a);
    };
    while (std::getline(in, word, ',')) {
        if (word.empty()) continue;
        if (word == "none") continue;
        if (word == "all") {
            for (std::size_t i = 0; i < kAttackCount; ++i)
                if (static_cast<Attack>(i) != Attack::previous_session || have_replay_file) add(static_cast<Attack>(i));
            continue;
        }
        const auto a = parse_attack(word);
        if (!a) {
            std::string names;
            for (auto n : kAttackNames) names += std::string(names.empty() ? "" : ", ") + std::string(n);
            throw std::invalid_argument("--attack: '" + word + "' is not an attack (allowed: all, none, " + names + ")");
        }
        if (*a == Attack::previous_session && !have_replay_file)
            throw std::invalid_argument("--attack previous_session needs --replay FILE (frames of an earlier run)");
        add(*a);
    }
    return out;
}

nlohmann::ordered_json AttackReport::to_json(const std::vector<Attack>& run) const {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (Attack a : run) {
        const AttackCounts& c = (*this)[a];
        nlohmann::ordered_json e{{"sent", c.sent},           {"to_group", c.to_group}, {"to_master", c.to_master},
                                 {"send_errors", c.send_errors}, {"skipped", c.skipped}};
        if (a == Attack::spoof_d || a == Attack::spoof_d_wrong_key) {
            e["ahead_of_master"] = c.ahead_of_master;
            e["behind_master"] = c.behind_master;
        }
        if (a == Attack::previous_session)
            e["by_type"] = {{"a_request", c.by_type[0]}, {"b", c.by_type[1]}, {"d", c.by_type[2]}};
        if (is_flood(a)) {
            e["flood_rate_fps"] = c.flood_rate_fps;
            e["batches"] = c.batches;
            e["behind_batches"] = c.behind_batches;
            e["active_s"] = c.active_s;
            e["achieved_fps"] = c.achieved_fps();
        }
        if (a == Attack::flood_foreign) {
            nlohmann::ordered_json k = nlohmann::ordered_json::object();
            for (std::size_t i = 0; i < kForeignKinds; ++i) k[std::string(kForeignKindNames[i])] = c.by_kind[i];
            e["by_kind"] = k;
        }
        j[std::string(to_string(a))] = e;
    }
    return j;
}

}  // namespace vdc::rogue
