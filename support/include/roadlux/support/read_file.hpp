#pragma once
// Opening input files without surprises: a FIFO, a device or a folder in place of a file
// would block a reader in open() or read() (the server's render loop among them), so only
// regular files are read, opened with O_NONBLOCK to find out without waiting, and at most a
// stated number of bytes.

#include <cstdint>
#include <cstdio>
#include <string>

#include "roadlux/support/error.hpp"

namespace roadlux::support {

// The whole file, if it is a regular file of at most max_bytes. Errors name the path and say
// what it is instead ("a FIFO", "a device", "a folder") or how large.
Result<std::string> read_regular_file(const std::string& path, uint64_t max_bytes, const char* what = "file");

// The size of a regular file, checked without blocking, for readers that open it themselves
// (std::ifstream, OpenImageIO).
Result<uint64_t> regular_file_size(const std::string& path, const char* what = "file");

// A stdio stream on a regular file (for readers that seek), or the reason there is none.
Result<std::FILE*> open_regular_file(const std::string& path, const char* what = "file");

}  // namespace roadlux::support
