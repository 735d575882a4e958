// Against a power loss, not only a crash of the process: a file's bytes
// reach the disk by fsync of the file, and its name (a new file, a rename)
// by fsync of the directory holding it.
#pragma once

#include <filesystem>

namespace imr::engine {

// fsync of an open descriptor, retried on EINTR; throws std::runtime_error
// naming `what` on failure.
void sync_fd(int fd, const std::filesystem::path& what);
// Opens `path` (a file or a directory) read-only and fsyncs it.
void sync_path(const std::filesystem::path& path);
// The directory holding `file`: makes its creation or rename durable.
void sync_parent(const std::filesystem::path& file);

// One writer per output directory: an advisory lock (flock) on the
// directory itself, held until the process exits (the kernel releases it on
// exit, a crash or kill -9, so it can never be left stale). Creates `dir` if
// it does not exist. Throws std::runtime_error naming the holder's PID when
// another process holds it; does nothing when `dir` is a file (the caller
// refuses that).
void lock_output_dir(const std::filesystem::path& dir);

}  // namespace imr::engine
