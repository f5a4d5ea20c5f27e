// Writes the fuzz seed corpus: every golden vector of docs/protocol.md (```hex golden=…
// blocks), prefixed with each selector byte of fuzz_decoders.cpp.
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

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
    std::filesystem::create_directories(argv[2]);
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
                std::ofstream out(std::string(argv[2]) + "/" + name + "_" + std::to_string(sel), std::ios::binary);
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
    std::cout << "vdc_fuzz_seeds: wrote " << written << " seeds to " << argv[2] << "\n";
    return 0;
}
