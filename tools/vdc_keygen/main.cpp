// vdc-keygen: the bus key file every station of one bus shares (docs/security.md, "Keys").
//
//   vdc-keygen [--key-id N] FILE     make a new random key (FILE must not exist; written 0600)
//   vdc-keygen --show FILE           check a key file as the programs do, print its id and fingerprint
//
// The fingerprint names a key without showing it, so two stations' files can be compared.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>

#include "vdcbus/robot/key_file.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

int main(int argc, char** argv) {
    CLI::App app{"vdc-keygen: make a bus key file (32 random bytes and a key id, YAML, mode 0600) or check one "
                 "and print its key id and fingerprint (docs/security.md)"};
    vdc::support::add_version_flag(app, "vdc-keygen");
    std::string file, json_path;
    unsigned key_id = 1;
    bool show = false;
    app.add_option("FILE", file, "the key file to make (must not exist yet) or, with --show, to check")->required();
    app.add_option("--key-id", key_id, "the key's id, carried in every tagged frame (0-7)")
        ->check(CLI::Range(0, 7))
        ->capture_default_str();
    app.add_flag("--show", show, "check FILE as vdc-master and vdc-moduled do and print its id and fingerprint");
    app.add_option("--json", json_path, "also write {file, key_id, fingerprint} as JSON to FILE (- for stdout)");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    vdc::support::make_program_logger("vdc-keygen");
    try {
        if (!show) vdc::write_new_bus_key(file, static_cast<std::uint8_t>(key_id));
        const vdc::proto::AuthKey key = vdc::load_bus_key(file);
        const std::string fp = vdc::key_fingerprint(key);
        if (json_path != "-")
            std::printf("%s: key id %u, fingerprint %s%s\n", file.c_str(), unsigned{key.id}, fp.c_str(),
                        show ? "" : " (new; mode 0600: copy it to every station of the bus, keep it 0600)");
        if (!json_path.empty())
            vdc::support::write_json({{"file", file}, {"key_id", key.id}, {"fingerprint", fp}}, json_path);
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 2;  // the file named on the command line cannot be used: a usage error
    }
    return 0;
}
