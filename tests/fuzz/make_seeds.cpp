// Writes the generated fuzz seeds into OUT_DIR/<target>/:
//   decoders       every golden vector of docs/protocol.md (```hex golden=… blocks), prefixed
//                  with each selector byte of fuzz_decoders.cpp;
//   module_node    for every setup of fuzz_module_node.cpp, cycles of A, B and D as its master
//                  sends them, then a stop and an enable;
//   master_frames  for every setup of fuzz_master_frames.cpp, cycles run with a module's
//                  replies lost for a while, an A and a C reply of plausible values, a resume.
// The records are the targets' own formats (see the comments at their run() functions).
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

using Bytes = std::vector<unsigned char>;

void write(const std::string& path, const Bytes& b) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// fuzz_module_node's value(): selector 4 and an int16 of 1/327.68 units.
void node_value(Bytes& b, double v) {
    const auto i = static_cast<std::int16_t>(v * 327.68);
    b.insert(b.end(), {4, static_cast<unsigned char>(i & 0xff), static_cast<unsigned char>((i >> 8) & 0xff)});
}

int module_node_seeds(const std::string& dir) {
    int n = 0;
    for (unsigned char setup = 0; setup < 8; ++setup) {
        const unsigned char tag = (setup & 4) ? 0x20 : 0;
        Bytes b{setup};
        for (int cycle = 0; cycle < 8; ++cycle) {
            b.insert(b.end(), {static_cast<unsigned char>(2 | tag), 50, 1, 0});  // A, 1 ms later, next cycle
            b.insert(b.end(), {static_cast<unsigned char>(3 | tag), 2});         // B
            for (double v : {0.01, -0.02, 0.03, 0.1, -0.2, 0.3, 0.012, -0.018, 0.031, 0.12, -0.19, 0.33, 0.45, 0.0, 0.0, 9.81})
                node_value(b, v);
            b.push_back(1);  // with the required accelerations
            for (double v : {0.1, 0.2, -0.1, 0.5, -0.4, 0.2, 0.3}) node_value(b, v);
            b.insert(b.end(), {static_cast<unsigned char>(4 | tag), 2});  // D
            node_value(b, 0.5 + 0.1 * cycle);
            b.push_back((setup & 1) ? 1 : 0);  // torque mode: D as the joint torque
        }
        write(dir + "/cycles_" + std::to_string(setup), b);
        // Stop to the group, then enable to the module, then a cycle again.
        b.insert(b.end(), {static_cast<unsigned char>(5 | tag), 5, 3, 1});
        b.insert(b.end(), {static_cast<unsigned char>(5 | 0x08 | tag), 5, 1, 0});
        b.insert(b.end(), {static_cast<unsigned char>(2 | tag), 50, 1, 0});
        write(dir + "/stop_enable_" + std::to_string(setup), b);
        n += 2;
    }
    return n;
}

int master_frames_seeds(const std::string& dir) {
    int n = 0;
    for (unsigned char setup : {0, 1, 2, 3, 4, 5, 8, 16, 17}) {
        Bytes b{setup};
        b.insert(b.end(), {6, 0, 0, 0x40});         // nothing lost: 3 cycles
        b.insert(b.end(), {6, 0, 0, 0x01 | 0x20});  // module 1 silent for 2 cycles
        b.insert(b.end(), {6, 0, 0, 0x00});         // back
        b.insert(b.end(), {2, 10, 0, 0x02, 4, 0x10, 0x00, 4, 0x20, 0x00});  // an A reply of module 1
        b.insert(b.end(), {3, 10, 0, 0x02});                               // a C reply of module 1
        for (int i = 0; i < 6; ++i) b.insert(b.end(), {4, 0x00, static_cast<unsigned char>(i)});
        b.insert(b.end(), {7, 0, 0, 0x20});  // a resume
        write(dir + "/run_" + std::to_string(setup), b);
        ++n;
    }
    return n;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 3) {
        std::cerr << "usage: vdc_fuzz_seeds DOC.md OUT_DIR\n";
        return 2;
    }
    std::ifstream doc(argv[1]);
    if (!doc) {
        std::cerr << "vdc_fuzz_seeds: cannot open " << argv[1] << "\n";
        return 1;
    }
    const std::string top = argv[2];
    for (const char* t : {"decoders", "module_node", "master_frames"}) std::filesystem::create_directories(top + "/" + t);
    std::string line, name, digits;
    bool in = false;
    int written = 0;
    while (std::getline(doc, line)) {
        if (!in && line.rfind("```hex golden=", 0) == 0) {
            name = line.substr(line.find('=') + 1);
            digits.clear();
            in = true;
        } else if (in && line.rfind("```", 0) == 0) {
            in = false;
            std::vector<unsigned char> bytes;
            for (std::size_t i = 0; i + 1 < digits.size(); i += 2) bytes.push_back(std::stoul(digits.substr(i, 2), nullptr, 16));
            for (unsigned char sel = 0; sel < 7; ++sel) {
                std::ofstream out(top + "/decoders/" + name + "_" + std::to_string(sel), std::ios::binary);
                out.put(static_cast<char>(sel));
                out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
                ++written;
            }
        } else if (in) {
            for (char c : line)
                if (std::isxdigit(static_cast<unsigned char>(c))) digits += c;
        }
    }
    if (written == 0) {
        std::cerr << "vdc_fuzz_seeds: no ```hex golden= blocks in " << argv[1] << "\n";
        return 1;
    }
    const int node = module_node_seeds(top + "/module_node");
    const int master = master_frames_seeds(top + "/master_frames");
    std::cout << "vdc_fuzz_seeds: wrote " << written << " decoder, " << node << " module-node and " << master
              << " master seeds to " << top << "\n";
    return 0;
}
