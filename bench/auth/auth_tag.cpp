// bench_auth_tag: the cost per frame of computing and of checking a 16-byte keyed tag over a
// vdc message, for the primitives libsodium offers, against the CRC-32C the codec computes
// over the same bytes today (the baseline, timed in the same run; docs/benchmarks.md):
//
//   blake2b   keyed BLAKE2b, 16-byte output (crypto_generichash with a 32-byte key)
//   hmac256   HMAC-SHA-256, truncated to 16 bytes (crypto_auth_hmacsha256)
//   hmac512   HMAC-SHA-512-256, truncated to 16 bytes (crypto_auth_hmacsha512256)
//   aes_gcm   AES-256-GCM with the message as additional data and no plaintext: the GHASH tag
//             (crypto_aead_aes256gcm; only where the CPU has AES-NI and PCLMUL)
//
// Check = compute + constant-time compare (sodium_memcmp). Sizes: 40 bytes (the seed's
// package), 64 (a CAN FD frame's worth), 200 (a B for 3 modules), 1500 (a full Ethernet frame:
// the B of 12 modules is 740). Prints ns per frame and the ratio to CRC-32C; --json FILE|-.
#include <benchmark/benchmark.h>
#include <sodium.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/support/json_output.hpp"

namespace {

constexpr std::size_t kTag = 16;
constexpr std::array<std::size_t, 4> kSizes{40, 64, 200, 1500};
std::array<std::uint8_t, 32> g_key{};

using TagFn = void (*)(std::span<const std::uint8_t> msg, std::uint8_t* tag);

void crc(std::span<const std::uint8_t> m, std::uint8_t* tag) {
    const std::uint32_t c = vdc::proto::crc32c(m);
    std::memcpy(tag, &c, sizeof c);
}
void blake2b(std::span<const std::uint8_t> m, std::uint8_t* tag) {
    crypto_generichash(tag, kTag, m.data(), m.size(), g_key.data(), g_key.size());
}
void hmac256(std::span<const std::uint8_t> m, std::uint8_t* tag) {
    std::array<std::uint8_t, crypto_auth_hmacsha256_BYTES> full{};
    crypto_auth_hmacsha256(full.data(), m.data(), m.size(), g_key.data());
    std::memcpy(tag, full.data(), kTag);
}
void hmac512(std::span<const std::uint8_t> m, std::uint8_t* tag) {
    std::array<std::uint8_t, crypto_auth_hmacsha512256_BYTES> full{};
    crypto_auth_hmacsha512256(full.data(), m.data(), m.size(), g_key.data());
    std::memcpy(tag, full.data(), kTag);
}
void aes_gcm(std::span<const std::uint8_t> m, std::uint8_t* tag) {
    // The nonce would be (session, cycle, type, sender): unique per key and message.
    static const std::array<std::uint8_t, crypto_aead_aes256gcm_NPUBBYTES> nonce{};
    unsigned long long mac_len = 0;
    crypto_aead_aes256gcm_encrypt_detached(nullptr, tag, &mac_len, nullptr, 0, m.data(), m.size(), nullptr,
                                           nonce.data(), g_key.data());
}

struct Primitive {
    const char* name;
    TagFn fn;
};
std::vector<Primitive> primitives() {
    std::vector<Primitive> p{{"crc32c", crc}, {"blake2b", blake2b}, {"hmac256", hmac256}, {"hmac512", hmac512}};
    if (crypto_aead_aes256gcm_is_available()) p.push_back({"aes_gcm", aes_gcm});
    return p;
}

void compute(benchmark::State& st, TagFn fn, std::size_t n) {
    std::vector<std::uint8_t> msg(n, 0x5A);
    std::array<std::uint8_t, 32> tag{};
    for (auto _ : st) {
        fn(msg, tag.data());
        benchmark::DoNotOptimize(tag);
        ++msg[0];  // a new message each time
    }
}
void check(benchmark::State& st, TagFn fn, std::size_t n) {
    std::vector<std::uint8_t> msg(n, 0x5A);
    std::array<std::uint8_t, 32> tag{}, got{};
    fn(msg, got.data());
    for (auto _ : st) {
        fn(msg, tag.data());
        const int ok = sodium_memcmp(tag.data(), got.data(), kTag);
        benchmark::DoNotOptimize(ok);
    }
}

class Collector : public benchmark::ConsoleReporter {
public:
    void ReportRuns(const std::vector<Run>& runs) override {
        for (const Run& r : runs)
            if (!r.error_occurred && (r.run_type == Run::RT_Iteration ? r.repetitions <= 1 : r.aggregate_name == "median"))
                ns_[r.run_name.function_name] = r.GetAdjustedRealTime();
        ConsoleReporter::ReportRuns(runs);
    }
    double ns(const std::string& name) const {
        const auto it = ns_.find(name);
        return it == ns_.end() ? 0.0 : it->second;
    }

private:
    std::map<std::string, double> ns_;
};

std::string name(const char* what, const char* prim, std::size_t n) {
    return std::string(what) + "/" + prim + "/" + std::to_string(n);
}

}  // namespace

int main(int argc, char** argv) {
    std::string json_path;
    std::vector<char*> args{argv[0]};
    static char interleave[] = "--benchmark_enable_random_interleaving=true";
    static char reps[] = "--benchmark_repetitions=5";
    args.push_back(interleave);
    args.push_back(reps);
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--json") == 0 && i + 1 < argc) {
            json_path = argv[++i];
        } else if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
            std::printf("bench_auth_tag: ns per frame to compute and to check a 16-byte keyed tag (keyed BLAKE2b,\n"
                        "HMAC-SHA-256, HMAC-SHA-512-256, AES-256-GCM where available) against CRC-32C, for 40, 64,\n"
                        "200 and 1500-byte messages; prints the ratio to CRC-32C.\n"
                        "  --json FILE|-   also write the table as JSON (- = stdout)\n"
                        "  plus Google Benchmark's options (--benchmark_filter, --benchmark_repetitions, ...)\n");
            return 0;
        } else {
            args.push_back(argv[i]);
        }
    }
    if (sodium_init() < 0) {
        std::fprintf(stderr, "bench_auth_tag: sodium_init failed\n");
        return 1;
    }
    randombytes_buf(g_key.data(), g_key.size());
    int nargs = static_cast<int>(args.size());
    benchmark::Initialize(&nargs, args.data());
    if (benchmark::ReportUnrecognizedArguments(nargs, args.data())) return 2;
    const auto prims = primitives();
    for (const Primitive& p : prims)
        for (std::size_t n : kSizes) {
            benchmark::RegisterBenchmark(name("compute", p.name, n).c_str(), compute, p.fn, n);
            if (std::strcmp(p.name, "crc32c") != 0)
                benchmark::RegisterBenchmark(name("check", p.name, n).c_str(), check, p.fn, n);
        }
    Collector collector;
    benchmark::RunSpecifiedBenchmarks(&collector);
    benchmark::Shutdown();

    nlohmann::ordered_json out = {{"benchmark", "auth_tag"},
                                  {"time", "real_ns_per_frame"},
                                  {"statistic", "median of repetitions"},
                                  {"tag_bytes", kTag},
                                  {"aes_gcm_available", crypto_aead_aes256gcm_is_available() != 0},
                                  {"rows", nlohmann::ordered_json::array()}};
    std::printf("\n16-byte tag per frame, ns (median of repetitions); x = ratio to CRC-32C of the same bytes\n");
    std::printf("%-8s %6s %10s %22s %22s\n", "tag", "bytes", "crc32c_ns", "compute_ns (x)", "check_ns (x)");
    for (const Primitive& p : prims) {
        if (std::strcmp(p.name, "crc32c") == 0) continue;
        for (std::size_t n : kSizes) {
            const double base = collector.ns(name("compute", "crc32c", n));
            const double c = collector.ns(name("compute", p.name, n)), v = collector.ns(name("check", p.name, n));
            if (base <= 0 || c <= 0) continue;
            std::printf("%-8s %6zu %10.1f %14.1f (%5.1fx) %14.1f (%5.1fx)\n", p.name, n, base, c, c / base, v, v / base);
            out["rows"].push_back({{"tag", p.name}, {"bytes", n}, {"crc32c_ns", base}, {"compute_ns", c},
                                   {"check_ns", v}, {"compute_ratio_to_crc", c / base}, {"check_ratio_to_crc", v / base}});
        }
    }
    if (!json_path.empty()) vdc::support::write_json(out, json_path);
    return 0;
}
