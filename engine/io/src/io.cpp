#include "manitrack/engine/io.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <random>

#include "manitrack/sdk/error.hpp"

namespace manitrack::io {
namespace {

std::string reason(int err) { return std::strerror(err); }

std::string article(const std::string& what) {
  return (!what.empty() && std::strchr("aeiouAEIOU", what[0])) ? "an " + what : "a " + what;
}

// Refuses what cannot be a readable input file, with the reason.
void check_input_path(const std::string& path, const std::string& what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    throw Error(path + ": cannot open " + what + " (" + reason(err) + ")");
  }
  if (S_ISDIR(st.st_mode)) {
    throw Error(path + ": is a directory, expected " + article(what) + " (" + reason(EISDIR) + ")");
  }
  if (!S_ISREG(st.st_mode) && !S_ISFIFO(st.st_mode) && !S_ISCHR(st.st_mode)) {
    throw Error(path + ": is not a regular file, expected " + article(what));
  }
}

std::string read_fd(int fd, const std::string& name, const std::string& what) {
  std::string out;
  // A regular file's size is known: one allocation instead of doubling (a model file is tens
  // of MB, and every doubling copies it and touches fresh pages).
  struct stat st;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) out.reserve(static_cast<std::size_t>(st.st_size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n > 0) {
      out.append(buf, static_cast<std::size_t>(n));
    } else if (n == 0) {
      return out;
    } else if (errno != EINTR) {
      const int err = errno;
      throw Error(name + ": read error in " + what + " after " + std::to_string(out.size()) + " bytes (" +
                  reason(err) + ")");
    }
  }
}

// Temporaries of live AtomicOutputs and AtomicDirectories, in plain arrays the signal handler
// can read without allocating or locking (async-signal-safe: only open, getdents64, unlinkat,
// close, signal and raise are called there).
constexpr int kSlots = 64;
constexpr std::size_t kPathMax = 4096;
char g_temp_paths[kSlots][kPathMax];
volatile std::sig_atomic_t g_slot_used[kSlots];    // 0 free, 1 file, 2 directory
std::mutex g_slot_mutex;

int claim_slot(const std::string& path, bool directory) {
  if (path.size() + 1 > kPathMax) return -1;  // too long to remember; the destructor still removes it
  std::lock_guard<std::mutex> lock(g_slot_mutex);
  for (int i = 0; i < kSlots; ++i) {
    if (!g_slot_used[i]) {
      std::memcpy(g_temp_paths[i], path.c_str(), path.size() + 1);
      g_slot_used[i] = directory ? 2 : 1;
      return i;
    }
  }
  return -1;
}

void release_slot(int slot) {
  if (slot < 0) return;
  std::lock_guard<std::mutex> lock(g_slot_mutex);
  g_slot_used[slot] = 0;
}

// Removes everything inside the directory `dir_fd` (then closes it), with system calls only:
// the signal handler cannot use opendir() (it allocates) or std::filesystem. The temporary
// folders of the apps are shallow (manitrack-synth: <fold>/<sequence>/<file>); deeper levels
// than kMaxDepth are left, and the final unlinkat of the folder then fails harmlessly.
constexpr int kMaxDepth = 16;
struct LinuxDirent64 {
  ino64_t d_ino;
  off64_t d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[];
};
void remove_directory_contents(int dir_fd, int depth) {
  alignas(8) char buf[4096];
  for (;;) {
    const long n = ::syscall(SYS_getdents64, dir_fd, buf, sizeof buf);
    if (n <= 0) break;
    bool removed = false;
    for (long off = 0; off < n;) {
      const auto* e = reinterpret_cast<const LinuxDirent64*>(buf + off);
      off += e->d_reclen;
      const char* name = e->d_name;
      if (name[0] == '.' && (name[1] == 0 || (name[1] == '.' && name[2] == 0))) continue;
      if (::unlinkat(dir_fd, name, 0) == 0) {
        removed = true;
        continue;
      }
      if (depth < kMaxDepth) {
        const int sub = ::openat(dir_fd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
        if (sub >= 0) remove_directory_contents(sub, depth + 1);
      }
      if (::unlinkat(dir_fd, name, AT_REMOVEDIR) == 0) removed = true;
    }
    // Entries were removed while reading: start again from the beginning of what is left.
    if (removed) ::lseek(dir_fd, 0, SEEK_SET);
    else break;
  }
  ::close(dir_fd);
}

void remove_directory_tree(const char* path) {
  const int fd = ::open(path, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd >= 0) remove_directory_contents(fd, 0);
  ::rmdir(path);
}

extern "C" void remove_temporaries_and_reraise(int sig) {
  for (int i = 0; i < kSlots; ++i) {
    if (g_slot_used[i] == 1) ::unlink(g_temp_paths[i]);
    if (g_slot_used[i] == 2) remove_directory_tree(g_temp_paths[i]);
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

}  // namespace

std::string read_file(const std::string& path, const std::string& what) {
  check_input_path(path, what);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    throw Error(path + ": cannot open " + what + " (" + reason(err) + ")");
  }
  try {
    std::string text = read_fd(fd, path, what);
    ::close(fd);
    return text;
  } catch (...) {
    ::close(fd);
    throw;
  }
}

std::string read_stdin() {
  return read_fd(STDIN_FILENO, "<stdin>", "standard input");
}

void open_input(std::ifstream& in, const std::string& path, const std::string& what) {
  check_input_path(path, what);
  errno = 0;
  in.open(path, std::ios::binary);
  if (!in) {
    const int err = errno ? errno : EACCES;
    throw Error(path + ": cannot open " + what + " (" + reason(err) + ")");
  }
}

void install_signal_cleanup() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction sa {};
      sa.sa_handler = remove_temporaries_and_reraise;
      sigemptyset(&sa.sa_mask);
      sa.sa_flags = 0;
      ::sigaction(sig, &sa, nullptr);
    }
  });
}

AtomicOutput::AtomicOutput(std::string path) : path_(std::move(path)) {
  temp_ = path_ + ".tmp-" + std::to_string(::getpid());
  slot_ = claim_slot(temp_, false);
  errno = 0;
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    const int err = errno;
    release_slot(slot_);
    slot_ = -1;
    throw Error("cannot write '" + temp_ + "' (for '" + path_ + "'): " + reason(err ? err : EACCES));
  }
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    if (out_.is_open()) out_.close();
    std::remove(temp_.c_str());
  }
  release_slot(slot_);
}

void AtomicOutput::write(const std::string& text) {
  errno = 0;
  out_.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!out_) {
    const int err = errno;
    throw Error("writing '" + temp_ + "' failed (" + (err ? reason(err) : std::string("disk full?")) + "); '" +
                path_ + "' is unchanged");
  }
}

void AtomicOutput::flush() {
  errno = 0;
  out_.flush();
  if (!out_) {
    const int err = errno;
    throw Error("writing '" + temp_ + "' failed (" + (err ? reason(err) : std::string("disk full?")) + "); '" +
                path_ + "' is unchanged");
  }
}

void AtomicOutput::commit() {
  flush();
  errno = 0;
  out_.close();
  if (out_.fail()) {
    const int err = errno;
    throw Error("closing '" + temp_ + "' failed (" + (err ? reason(err) : std::string("disk full?")) + "); '" +
                path_ + "' is unchanged");
  }
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    throw Error("cannot rename '" + temp_ + "' to '" + path_ + "': " + reason(err));
  }
  committed_ = true;
}

void write_file_atomically(const std::string& path, const std::string& text) {
  AtomicOutput out(path);
  out.write(text);
  out.commit();
}

AtomicDirectory::AtomicDirectory(std::string path) : path_(std::move(path)) {
  namespace fs = std::filesystem;
  const fs::path target = fs::absolute(path_);
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  if (ec) throw Error("cannot create the folder of '" + path_ + "': " + ec.message());
  std::random_device random;
  for (int attempt = 0;; ++attempt) {
    const unsigned tag = random() % 1000000u;
    const fs::path temp =
        target.parent_path() / ("." + target.filename().string() + ".tmp-" + std::to_string(tag));
    if (fs::create_directory(temp, ec)) {
      temp_ = temp.string();
      break;
    }
    if (ec || attempt > 100) {
      throw Error("cannot create a temporary folder beside '" + path_ + "': " +
                  (ec ? ec.message() : std::string("every name tried exists")));
    }
  }
  slot_ = claim_slot(temp_, true);
}

AtomicDirectory::~AtomicDirectory() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove_all(temp_, ec);
  }
  release_slot(slot_);
}

void AtomicDirectory::commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(path_, ec)) fs::remove_all(path_, ec);
  if (ec) throw Error("cannot replace '" + path_ + "': " + ec.message());
  fs::rename(temp_, path_, ec);
  if (ec) throw Error("cannot rename '" + temp_ + "' to '" + path_ + "': " + ec.message());
  committed_ = true;
}

namespace {
[[noreturn]] void stdout_failed(int err) {
  throw Error(std::string("writing to standard output failed (") + (err ? reason(err) : std::string("I/O error")) +
              "); the output is incomplete");
}
}  // namespace

void write_stdout(const std::string& text) {
  finish_stdout();  // whatever std::cout holds goes first
  errno = 0;
  const std::size_t n = std::fwrite(text.data(), 1, text.size(), stdout);
  if (n != text.size()) stdout_failed(errno);
  if (std::fflush(stdout) != 0) stdout_failed(errno);
}

void finish_stdout() {
  errno = 0;
  std::cout.flush();
  int err = errno;
  bool failed = !std::cout;
  errno = 0;
  if (std::fflush(stdout) != 0) {
    failed = true;
    if (!err) err = errno;
  }
  if (failed || std::ferror(stdout)) stdout_failed(err);
}

}  // namespace manitrack::io
