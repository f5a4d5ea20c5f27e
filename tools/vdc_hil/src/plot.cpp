#include "plot.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "process.hpp"

namespace vdc::hil {
namespace {

std::map<std::string, int> header_columns(const std::string& csv) {
    std::ifstream f(csv);
    if (!f) throw std::runtime_error("--plot: the master's log " + csv + " was not written");
    std::string line;
    std::getline(f, line);
    std::map<std::string, int> cols;
    std::istringstream in(line);
    std::string name;
    for (int i = 1; std::getline(in, name, ','); ++i) {
        while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
        cols[name] = i;  // gnuplot columns are 1-based
    }
    return cols;
}

int need(const std::map<std::string, int>& cols, const std::string& name, const std::string& csv) {
    auto it = cols.find(name);
    if (it == cols.end()) throw std::runtime_error("--plot: " + csv + " has no column " + name);
    return it->second;
}

std::string quoted(const std::string& s) {
    std::string o = "'";
    for (char c : s) o += c == '\'' ? std::string("''") : std::string(1, c);
    return o + "'";
}

}  // namespace

std::string plot_script(const std::string& csv, const std::string& png, const std::string& title) {
    const auto cols = header_columns(csv);
    const int t = need(cols, "t_s", csv), comm = need(cols, "comm_us", csv);
    std::vector<int> q, q_des;
    for (int k = 1; cols.count("q_" + std::to_string(k)); ++k) {
        q.push_back(need(cols, "q_" + std::to_string(k), csv));
        q_des.push_back(need(cols, "q_des_" + std::to_string(k), csv));
    }
    if (q.empty()) throw std::runtime_error("--plot: " + csv + " has no column q_1");
    std::ostringstream s;
    s << "set terminal pngcairo size 1400,1500 noenhanced font ',10'\n"
      << "set output " << quoted(png) << "\n"
      << "set datafile separator ','\n"
      << "set key outside right top\n"
      << "set grid\n"
      << "set multiplot layout 3,1 title " << quoted(title) << "\n"
      << "set title 'joint positions: q (solid) and q_d (dashed)'\n"
      << "set xlabel 't [s]'\nset ylabel 'rad'\n"
      << "plot ";
    for (std::size_t k = 0; k < q.size(); ++k) {
        s << (k ? ", \\\n     " : "") << quoted(csv) << " every ::1 using " << t << ":" << q[k]
          << " with lines lw 1.5 lc " << k + 1 << " title 'q" << k + 1 << "', " << quoted(csv) << " every ::1 using "
          << t << ":" << q_des[k] << " with lines dt 2 lc " << k + 1 << " title 'q_des" << k + 1 << "'";
    }
    s << "\nset title 'tracking error q_d - q'\nset ylabel 'mrad'\nplot ";
    for (std::size_t k = 0; k < q.size(); ++k)
        s << (k ? ", \\\n     " : "") << quoted(csv) << " every ::1 using " << t << ":(1000*($" << q_des[k] << "-$"
          << q[k] << ")) with lines lc " << k + 1 << " title 'e" << k + 1 << "'";
    // Bins of 5 us; log scale so the rare scheduling tails stay visible next to the bulk.
    s << "\nset title 'communication time per cycle (A request sent -> D sent), 5 us bins'\n"
      << "set xlabel 'us'\nset ylabel 'cycles'\nset logscale y\nset style fill solid 0.6\n"
      << "binw = 5.0\nbin(x) = binw*floor(x/binw) + binw/2\nset boxwidth binw*0.9\n"
      << "plot " << quoted(csv) << " every ::1 using (bin($" << comm << ")):(1.0) smooth frequency with boxes lc 7"
      << " title 'comm_us'\n"
      << "unset multiplot\nunset output\n";
    return s.str();
}

void write_plot(const std::string& csv, const std::string& png, const std::string& title,
                const std::string& script_path) {
    {
        std::ofstream f(script_path);
        f << plot_script(csv, png, title);
        if (!f) throw std::runtime_error("--plot: cannot write " + script_path);
    }
    std::error_code ec;
    std::filesystem::remove(png, ec);
    auto r = run_command({"gnuplot", script_path});
    if (!r.status.ok()) throw std::runtime_error("--plot: gnuplot " + script_path + " failed (" + r.status.text() + "): " + r.output);
    if (!std::filesystem::exists(png) || std::filesystem::file_size(png) == 0)
        throw std::runtime_error("--plot: gnuplot wrote no image to " + png);
}

}  // namespace vdc::hil
