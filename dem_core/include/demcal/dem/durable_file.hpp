// Durable, atomic file writes and the process-wide stop request.
//
// Every result and checkpoint file of demcal is written through these: the
// content goes to a temporary name in the same folder, is flushed to disk
// (fsync), renamed over the final name (atomic on POSIX within one file
// system), and the folder is fsynced so the rename itself survives a power
// loss. A reader therefore sees either the old file or the new one, never a
// torn one, whatever kills the writer (SIGKILL, OOM, power).
//
// The stop request: apps/ installs SIGINT/SIGTERM handlers that call
// RequestStop(signal); long runs (demcal spout, sensitivity) poll
// StopRequested() between steps, write a checkpoint and what they have,
// and return; the app exits 128 + signal. Libraries never install handlers.
#pragma once
#include <string>

namespace demcal::dem {

// Writes `text` to `path` atomically and durably. Throws std::runtime_error
// naming the file when any step fails (the temporary is removed).
void WriteFileAtomically(const std::string& path, const std::string& text);

// A unique temporary name beside `path` (same folder, so rename is atomic):
// "<dir>/.<name>.tmp.<pid>".
std::string TemporaryPathFor(const std::string& path);

// For writers that produce the file themselves (HDF5): fsync `tmp_path`,
// rename it to `path`, fsync the folder. Throws std::runtime_error.
void CommitFile(const std::string& tmp_path, const std::string& path);

// Async-signal-safe: records the signal number (first one wins).
void RequestStop(int signal_number) noexcept;
bool StopRequested() noexcept;
int StopSignal() noexcept;      // 0 when no stop was requested
void ClearStopRequest() noexcept;  // tests

}  // namespace demcal::dem
