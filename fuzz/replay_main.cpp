// Corpus replay without libFuzzer (ctest fuzz_corpus.<target>, any
// compiler): calls the target's LLVMFuzzerInitialize (when it has one) and
// then LLVMFuzzerTestOneInput on every file named on the command line or
// found in a folder named there, in sorted order. A reader finding aborts
// (fuzz/fuzz_common.hpp), so ctest sees the failure; the file being replayed
// is printed first. Exit 2 when no input was found (an empty or missing
// corpus folder must not pass silently).
//
// --mutate-s T [--seed S]: after the replay, a short mutation pass of T
// seconds (ctest fuzz_short.<target>, every CI run): inputs made from the
// corpus files by 1-4 random edits each (a byte flipped, set to a value
// readers treat specially, a range deleted or repeated, a cut), seeded, so
// a CI failure reproduces with the same seed. Not libFuzzer (no coverage
// guidance: scripts/fuzz.sh does that); each input is written to
// replay_last_input.bin in the working folder before it runs, so a finding
// leaves its input behind.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <random>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) __attribute__((weak));

namespace {
// One to four random edits of a copy of `in`.
std::vector<char> Mutate(const std::vector<char>& in, std::mt19937_64& rng) {
  std::vector<char> v = in;
  static constexpr char kSpecial[] = {0, '\xff', '\x7f', '\x80', '0', '9', '-', '.', 'e', ',', '\n', '"', '[', '='};
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    if (v.empty()) v.push_back(static_cast<char>(rng()));
    const std::size_t at = rng() % v.size();
    const std::size_t len = 1 + rng() % std::min<std::size_t>(v.size() - at, 64);
    switch (rng() % 6) {
      case 0: v[at] = static_cast<char>(v[at] ^ (1 << (rng() % 8))); break;
      case 1: v[at] = kSpecial[rng() % sizeof(kSpecial)]; break;
      case 2: v.erase(v.begin() + static_cast<long>(at), v.begin() + static_cast<long>(at + len)); break;
      case 3: {
        const std::vector<char> piece(v.begin() + static_cast<long>(at), v.begin() + static_cast<long>(at + len));
        v.insert(v.begin() + static_cast<long>(rng() % (v.size() + 1)), piece.begin(), piece.end());
        break;
      }
      case 4: v.resize(at); break;
      default: v[at] = static_cast<char>(rng()); break;
    }
  }
  return v;
}
}  // namespace

int main(int argc, char** argv) {
  if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  double mutate_s = 0;
  unsigned long long seed = 1;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--mutate-s" && a + 1 < argc) {
      mutate_s = std::atof(argv[++a]);
      continue;
    }
    if (arg == "--seed" && a + 1 < argc) {
      seed = std::strtoull(argv[++a], nullptr, 10);
      continue;
    }
    const fs::path p(argv[a]);
    if (fs::is_directory(p)) {
      for (const auto& e : fs::directory_iterator(p))
        if (e.is_regular_file()) files.push_back(e.path());
    } else if (fs::is_regular_file(p)) {
      files.push_back(p);
    } else {
      std::fprintf(stderr, "replay: %s: no such file or folder\n", argv[a]);
      return 2;
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "replay: no corpus files given\n");
    return 2;
  }
  std::size_t bytes = 0;
  std::vector<std::vector<char>> inputs;
  for (const fs::path& f : files) {
    std::fprintf(stderr, "replay: %s\n", f.c_str());
    std::ifstream in(f, std::ios::binary);
    const std::vector<char> buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(buf.data()), buf.size());
    bytes += buf.size();
    inputs.push_back(buf);
  }
  std::printf("replay: %zu inputs (%zu bytes), no finding\n", files.size(), bytes);
  if (mutate_s <= 0) return 0;
  std::mt19937_64 rng(seed);
  const auto t0 = std::chrono::steady_clock::now();
  long runs = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < mutate_s) {
    const std::size_t k = static_cast<std::size_t>(runs) % inputs.size();
    const std::vector<char> v = Mutate(inputs[k], rng);
    {
      std::ofstream last("replay_last_input.bin", std::ios::binary | std::ios::trunc);
      last.write(v.data(), static_cast<std::streamsize>(v.size()));
    }
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(v.data()), v.size());
    ++runs;
  }
  std::printf("mutate: %ld inputs from %zu seeds in %.1f s (seed %llu), no finding\n", runs, inputs.size(), mutate_s,
              seed);
  return 0;
}
