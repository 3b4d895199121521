// The frame every app's main shares, once: temporaries removed on SIGINT/SIGTERM (engine/io
// install_signal_cleanup), options parsed with Boost.Program_options, --help printed, and
// the exit status of a failure: 2 with the usage for a command-line error, 1 with the
// message for any other error. An app's main is its options and one call:
//
//   po::options_description options("Usage: manitrack-x ...\n\nOptions");
//   options.add_options()(...);
//   return app::run_app("manitrack-x", options, argc, argv, [&](const po::variables_map& vm) {
//     ...;            // throw po::error for a usage error, manitrack::Error otherwise
//     return 0;
//   });
#pragma once

#include <functional>

#include <boost/program_options.hpp>

namespace manitrack::app {

struct AppFrame {
  // Also print the help when the app is run without any argument (manitrack-synth).
  bool help_without_arguments = false;
};

// Parses `argv` into a variables_map (store; the help check; then notify, so that required
// options do not hide --help), prints `options` on --help / -h and returns 0, else returns
// what `body` returns. Errors: po::error -> "name: message" + usage on stderr, exit 2; any
// other std::exception -> "name: message" on stderr, exit 1. Standard output is flushed and
// checked before a successful exit (io::finish_stdout: a full disk is an error, not exit 0).
int run_app(const char* name, const boost::program_options::options_description& options, int argc, char** argv,
            const std::function<int(const boost::program_options::variables_map&)>& body, AppFrame frame = {});

}  // namespace manitrack::app
