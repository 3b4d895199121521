// File handling shared by every app and reader (docs/formats.md "Failure handling"):
//
//  * read_file: a whole input file as bytes. A directory, a missing or an unreadable file is a
//    manitrack::Error naming the path, what the file was meant to be and the system's reason
//    (errno), never an empty or truncated read.
//  * AtomicOutput / write_file_atomically: an output file is written to "<path>.tmp-<pid>" and
//    renamed over <path> only by commit(), so a failed run never replaces a good output. Every
//    write is checked (disk full, I/O error: an Error with errno). The temporary file is
//    removed by the destructor when commit() was not reached, and by the SIGINT/SIGTERM handler
//    of install_signal_cleanup() when the process is interrupted. One AtomicOutput streams too
//    (manitrack-track --stream --out: write + flush per line, commit at the end).
//  * AtomicDirectory: the same for a folder of outputs (manitrack-synth): written into a
//    temporary sibling folder, renamed over the target by commit(), removed with its contents
//    by the destructor or the signal handler otherwise.
//  * write_stdout / finish_stdout: writes to standard output whose failure (a closed pipe, a
//    full disk, /dev/full) is an Error instead of a silent exit 0.
#pragma once

#include <fstream>
#include <string>

namespace manitrack::io {

// Reads `path` completely. `what` names the expected content in messages ("BVH file",
// "sensor CSV"). Pipes and character devices (/dev/stdin, <(cmd)) are accepted; directories
// and other non-regular files are refused.
std::string read_file(const std::string& path, const std::string& what);
// Reads standard input completely (read errors are an Error).
std::string read_stdin();
// Opens `path` for reading line by line with the same checks as read_file.
void open_input(std::ifstream& in, const std::string& path, const std::string& what);

// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove every temporary file of a
// live AtomicOutput and every temporary folder of a live AtomicDirectory, then end the process with the signal's default action (so the exit
// status still says "killed by signal"). Idempotent.
void install_signal_cleanup();

class AtomicOutput {
 public:
  explicit AtomicOutput(std::string path);
  ~AtomicOutput();  // removes the temporary file unless committed
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::string& path() const { return path_; }
  const std::string& temporary_path() const { return temp_; }
  // Appends `text`; throws manitrack::Error (with errno) when the write fails.
  void write(const std::string& text);
  // Pushes buffered bytes to the file (stream mode: one line at a time); throws on failure.
  void flush();
  // Closes, checks and renames the temporary file to path(). Throws when any step fails
  // (the temporary file is then removed and path() is untouched).
  void commit();

 private:
  std::string path_, temp_;
  std::ofstream out_;
  int slot_ = -1;  // index in the signal handler's table of temporary files
  bool committed_ = false;
};

// A folder written as a whole: files go into temporary_path() ("<parent>/.<name>.tmp-<n>",
// created by the constructor, parents included); commit() replaces `path` (and whatever it
// held) by it. Not committed: the temporary folder and its contents are removed (destructor,
// or the SIGINT/SIGTERM handler of install_signal_cleanup()).
class AtomicDirectory {
 public:
  explicit AtomicDirectory(std::string path);
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  const std::string& path() const { return path_; }
  const std::string& temporary_path() const { return temp_; }
  void commit();

 private:
  std::string path_, temp_;
  int slot_ = -1;
  bool committed_ = false;
};

// Writes `text` to `path` through an AtomicOutput.
void write_file_atomically(const std::string& path, const std::string& text);

// Writes `text` to standard output and flushes it; throws manitrack::Error when it fails.
void write_stdout(const std::string& text);
// Flushes std::cout and stdout and throws manitrack::Error if any earlier write to them
// failed. Call before a successful exit of an app that writes results to stdout.
void finish_stdout();

}  // namespace manitrack::io
