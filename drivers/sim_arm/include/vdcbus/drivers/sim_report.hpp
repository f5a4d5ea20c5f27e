// What vdc-sim-arm writes at exit: the per-cycle truth as CSV and a JSON summary that
// includes the true (possibly perturbed) parameters, so tests know what adaptation should find.
#pragma once
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "vdcbus/drivers/plant_effects.hpp"
#include "vdcbus/drivers/sim_server.hpp"

namespace vdc::drv {

struct SimRunInfo {
    std::string robot_file;
    std::string clock;       // "lockstep" | "realtime"
    std::string integrator;  // MJCF spelling
    double rate_hz = 0.0;
    int substeps = 0;
    double timestep_s = 0.0;
    double perturb = 0.0;
    std::uint64_t seed = 0;
    std::string shm;
};

// Header: t,q1..qn,qd1..qdn,tau1..taun. std::runtime_error naming the file on failure.
void write_truth_csv(const std::string& path, int joints, const std::vector<double>& rows);

// The summary document; vdc-sim-arm writes it with support::write_json.
nlohmann::ordered_json summary_json(const SimRunInfo& info, const RobotDescription& truth, const SimRunSummary& summary);
// The plant's settings as the summary's "plant" object: the preset's name and every effect.
nlohmann::ordered_json plant_json(const std::string& preset, const PlantEffects& plant);
void write_text_file(const std::string& path, const std::string& text);

}  // namespace vdc::drv
