#include "impair.hpp"

#include <signal.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "naming.hpp"
#include "summary.hpp"

namespace vdc::hil {

std::vector<LinkImpairment> plan_impairments(const std::vector<std::string>& args, int modules) {
    std::vector<LinkImpairment> links;
    for (const std::string& a : args) {
        const auto colon = a.find(':');
        const std::string where = "--impair " + a + ": ";
        if (colon == std::string::npos)
            throw std::invalid_argument(where + "expected TARGET:SPEC, TARGET m, k1..k" + std::to_string(modules) +
                                        " or all (e.g. k2:drop=5%)");
        const std::string target = a.substr(0, colon);
        impair::ImpairSpec spec;
        try {
            spec = impair::parse_spec(a.substr(colon + 1));
        } catch (const impair::SpecError& e) {
            throw std::invalid_argument(where + e.what());
        }
        std::vector<int> mods;
        if (target == "all") {
            for (int k = 0; k <= modules; ++k) mods.push_back(k);
        } else if (target == "m") {
            mods.push_back(0);
        } else {
            int k = 0;
            const bool digits = target.size() >= 2 && target.size() <= 3 && target[0] == 'k' &&
                                target.find_first_not_of("0123456789", 1) == std::string::npos && target[1] != '0';
            if (digits) k = std::stoi(target.substr(1));
            if (!digits || k < 1 || k > modules)
                throw std::invalid_argument(where + "TARGET " + target + ": allowed m (the master's link), k1..k" +
                                            std::to_string(modules) + " (module K's) or all");
            mods.push_back(k);
        }
        for (int k : mods) {
            for (const auto& l : links)
                if (l.module == k)
                    throw std::invalid_argument(where + "link " + l.target() + " is already impaired by --impair " +
                                                l.given + "; one SPEC per link");
            links.push_back({k, a, spec});
        }
    }
    std::sort(links.begin(), links.end(), [](const auto& x, const auto& y) { return x.module < y.module; });
    return links;
}

std::uint64_t impair_seed(std::uint64_t hil_seed, int module) {
    return hil_seed * 1000 + static_cast<std::uint64_t>(module);
}

Impairments::Impairments(Options o, std::vector<LinkImpairment> links) : o_(std::move(o)) {
    for (auto& l : links) {
        Forwarder f;
        f.link = std::move(l);
        const int k = f.link.module;
        f.station_link = k == 0 ? master_host_link(o_.owner) : module_host_link(o_.owner, k);
        f.forwarder_link = impair_link(o_.owner, k);
        f.bridge_port = impair_bridge_port(o_.owner, k);
        f.json_path = o_.work_dir + "/impair-" + f.link.target() + ".json";
        fw_.push_back(std::move(f));
    }
}

void Impairments::start(Topology& topology) {
    for (auto& f : fw_) {
        topology.insert_forwarder(f.station_link, f.forwarder_link, f.bridge_port);
        std::error_code ec;
        std::filesystem::remove(f.json_path, ec);  // a --keep-logs directory used again
        // --a the station's side, --b the bridge's: a_to_b is what the station sends.
        std::vector<std::string> argv{o_.impair_bin, "--a", f.station_link, "--b", f.forwarder_link, "--seed",
                                      std::to_string(impair_seed(o_.seed, f.link.module)), "--priority",
                                      std::to_string(o_.priority), "--cpu", std::to_string(o_.cpu), "--json",
                                      f.json_path};
        if (!f.link.spec.none()) {
            argv.push_back("--spec");
            argv.push_back(impair::to_string(f.link.spec));
        }
        f.child = std::make_unique<Child>("vdc-impair " + f.link.target(), argv,
                                          o_.work_dir + "/impair-" + f.link.target() + ".out");
        f.child->start();
    }
    // Frames before its sockets are bound would pass nowhere: wait until each says it forwards.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    for (auto& f : fw_) {
        for (;;) {
            std::ifstream log(f.child->log_path());
            std::string all((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
            if (all.find("forwarding ") != std::string::npos) break;
            if (auto s = f.child->poll())
                throw std::runtime_error(f.child->name() + " exited during start-up (" + s->text() +
                                         "): " + f.child->log_tail(5));
            if (std::chrono::steady_clock::now() > until)
                throw std::runtime_error(f.child->name() + " did not start forwarding within 5 s: " +
                                         f.child->log_tail(5));
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
    }
}

void Impairments::stop(std::chrono::milliseconds grace) {
    for (auto& f : fw_)
        if (f.child) f.child->signal(SIGTERM);
    for (auto& f : fw_)
        if (f.child) f.child->stop(grace);
}

nlohmann::json Impairments::report() const {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& f : fw_) {
        std::string err;
        const nlohmann::json r = read_json_file(f.json_path, &err);
        nlohmann::json j{{"target", f.link.target()},
                         {"given", f.link.given},
                         {"spec", impair::to_string(f.link.spec)},
                         {"mechanism", "vdc-impair"},
                         {"links", {{"station", f.station_link}, {"forwarder", f.forwarder_link}, {"bridge_port", f.bridge_port}}},
                         {"seed", impair_seed(o_.seed, f.link.module)}};
        if (r.is_object() && r.contains("a_to_b")) {
            j["from_station"] = r["a_to_b"];
            j["to_station"] = r["b_to_a"];
            j["ended"] = r["ended"];
        } else {
            j["json_error"] = err.empty() ? std::string("no report") : err;
        }
        if (f.child) {
            Child& c = *f.child;
            const auto s = c.poll();
            j["exit"] = !s ? nlohmann::json(nullptr)
                           : s->exited ? nlohmann::json{{"exit_code", s->code}} : nlohmann::json{{"signal", s->signal}};
            j["command"] = join_command(c.argv());
        }
        out.push_back(j);
    }
    return out;
}

}  // namespace vdc::hil
