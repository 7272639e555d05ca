// Durable atomic writes and the stop request; see durable_file.hpp.
#include "demcal/dem/durable_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace demcal::dem {
namespace {
namespace fs = std::filesystem;

std::string Why() { return std::strerror(errno); }

void FsyncPath(const std::string& path, int flags, bool required) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) {
    if (required) throw std::runtime_error("cannot open " + path + " to flush it: " + Why());
    return;
  }
  const int rc = ::fsync(fd);
  const std::string why = rc != 0 ? Why() : "";
  ::close(fd);
  // Some file systems refuse fsync on a folder (EINVAL): the rename is still atomic.
  if (rc != 0 && required) throw std::runtime_error("cannot flush " + path + " to disk: " + why);
}

std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the stop flag must be usable from a signal handler");
}  // namespace

std::string TemporaryPathFor(const std::string& path) {
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  return (dir / ("." + p.filename().string() + ".tmp." + std::to_string(::getpid()))).string();
}

void CommitFile(const std::string& tmp_path, const std::string& path) {
  try {
    FsyncPath(tmp_path, O_RDONLY, true);
    if (std::rename(tmp_path.c_str(), path.c_str()) != 0)
      throw std::runtime_error("cannot rename " + tmp_path + " to " + path + ": " + Why());
  } catch (...) {
    std::remove(tmp_path.c_str());
    throw;
  }
  const fs::path p(path);
  FsyncPath(p.has_parent_path() ? p.parent_path().string() : ".", O_RDONLY | O_DIRECTORY, false);
}

void WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = TemporaryPathFor(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write " + tmp + ": " + Why());
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = Why();
      ::close(fd);
      std::remove(tmp.c_str());
      throw std::runtime_error("write failed: " + tmp + ": " + why);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const std::string why = Why();
    ::close(fd);
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot flush " + tmp + " to disk: " + why);
  }
  ::close(fd);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = Why();
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + why);
  }
  const fs::path p(path);
  FsyncPath(p.has_parent_path() ? p.parent_path().string() : ".", O_RDONLY | O_DIRECTORY, false);
}

void RequestStop(int signal_number) noexcept {
  int expected = 0;
  g_stop_signal.compare_exchange_strong(expected, signal_number > 0 ? signal_number : 1);
}
bool StopRequested() noexcept { return g_stop_signal.load(std::memory_order_relaxed) != 0; }
int StopSignal() noexcept { return g_stop_signal.load(std::memory_order_relaxed); }
void ClearStopRequest() noexcept { g_stop_signal.store(0); }

}  // namespace demcal::dem
