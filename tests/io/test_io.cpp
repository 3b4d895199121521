// engine/io: outputs appear whole or not at all (issue 13, "hardened inputs": a failed run never
// leaves a partial file or folder behind, nor replaces a good one).
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <string>

#include "manitrack/engine/io.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const manitrack::Error& e) {
    return e.what();
  }
  return "(no error)";
}

struct TempDir {
  fs::path dir = fs::temp_directory_path() / ("manitrack-io-" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(dir); }
  ~TempDir() { fs::remove_all(dir); }
};

}  // namespace

TEST_CASE("AtomicOutput: checked writes, nothing left behind on failure", "[io][hardening]") {
  TempDir t;
  const std::string target = (t.dir / "out.csv").string();
  io::write_file_atomically(target, "good\n");
  {
    io::AtomicOutput out(target);
    out.write("partial");
    CHECK(fs::exists(out.temporary_path()));
  }  // destroyed without commit: the temporary goes, the good file stays
  CHECK(io::read_file(target, "CSV") == "good\n");
  for (const auto& e : fs::directory_iterator(t.dir)) CHECK(e.path().filename() == "out.csv");
  CHECK_THAT(error_of([&] { io::write_file_atomically((t.dir / "no" / "x").string(), "x"); }),
             Contains("No such file or directory"));
}

TEST_CASE("AtomicDirectory: a folder appears whole or not at all", "[io][hardening]") {
  TempDir t;
  const fs::path target = t.dir / "out";
  {
    io::AtomicDirectory folder(target.string());
    const fs::path tmp = folder.temporary_path();
    CHECK(tmp.parent_path() == t.dir);
    fs::create_directories(tmp / "a" / "b");
    io::write_file_atomically((tmp / "a" / "b" / "x.csv").string(), "x\n");
    CHECK_FALSE(fs::exists(target));
  }  // not committed: the temporary folder goes with its contents
  CHECK(fs::is_empty(t.dir));
  fs::create_directories(target);
  io::write_file_atomically((target / "old.csv").string(), "old\n");
  {
    io::AtomicDirectory folder(target.string());
    io::write_file_atomically((fs::path(folder.temporary_path()) / "new.csv").string(), "new\n");
    folder.commit();
  }
  CHECK(io::read_file((target / "new.csv").string(), "CSV") == "new\n");
  CHECK_FALSE(fs::exists(target / "old.csv"));  // replaced as a whole
  int entries = 0;
  for (const auto& e : fs::directory_iterator(t.dir)) entries += e.path() != target;
  CHECK(entries == 0);
}
