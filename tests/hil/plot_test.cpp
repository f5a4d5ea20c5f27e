// vdc-hil's --plot script: it finds the master's CSV columns by name (q_k, q_des_k, comm_us)
// and refuses a log without them.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <stdexcept>
#include <string>

#include "plot.hpp"

namespace {

std::string write_csv(const std::string& header) {
    const std::string path = "/tmp/vdc_plot_test_" + std::to_string(::getpid()) + ".csv";
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs((header + "\n0,0,0.1,0.2,0.3,0.4,1,2,300,100,150,5,0,0\n").c_str(), f);
    std::fclose(f);
    return path;
}

TEST(HilPlot, DesiredPositionIsTheQDesColumn) {
    const std::string csv = write_csv(
        "cycle,t_s,q_1,q_2,q_des_1,q_des_2,tau_1,tau_2,comm_us,phase_a_us,phase_bc_us,wakeup_latency_us,missed,"
        "lost_replies");
    const std::string s = vdc::hil::plot_script(csv, "/tmp/x.png", "run");
    // gnuplot columns are 1-based: t_s 2, q_1 3, q_2 4, q_des_1 5, q_des_2 6, comm_us 9.
    EXPECT_NE(s.find("using 2:3 with lines lw 1.5 lc 1 title 'q1'"), std::string::npos) << s;
    EXPECT_NE(s.find("using 2:5 with lines dt 2 lc 1 title 'q_des1'"), std::string::npos) << s;
    EXPECT_NE(s.find("using 2:6 with lines dt 2 lc 2 title 'q_des2'"), std::string::npos) << s;
    EXPECT_NE(s.find("using 2:(1000*($5-$3))"), std::string::npos) << s;
    EXPECT_NE(s.find("using (bin($9))"), std::string::npos) << s;
    std::remove(csv.c_str());
}

TEST(HilPlot, LogWithoutDesiredPositionsIsRefused) {
    const std::string csv = write_csv("cycle,t_s,q_1,qd_1,tau_1,comm_us");
    try {
        vdc::hil::plot_script(csv, "/tmp/x.png", "run");
        FAIL() << "accepted a log without q_des_1";
    } catch (const std::runtime_error& e) {
        EXPECT_EQ(std::string(e.what()), "--plot: " + csv + " has no column q_des_1");
    }
    std::remove(csv.c_str());
}

}  // namespace
