#include "manitrack/app/command_line.hpp"

#include <iostream>

#include "manitrack/engine/io.hpp"

namespace po = boost::program_options;

namespace manitrack::app {

int run_app(const char* name, const po::options_description& options, int argc, char** argv,
            const std::function<int(const po::variables_map&)>& body, AppFrame frame) {
  io::install_signal_cleanup();  // an interrupted run leaves no temporary output behind
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, options), vm);
    if (vm.count("help") || (frame.help_without_arguments && argc == 1)) {
      std::cout << options << "\n";
      io::finish_stdout();
      return 0;
    }
    po::notify(vm);
    const int status = body(vm);
    if (status == 0) io::finish_stdout();
    return status;
  } catch (const po::error& e) {
    std::cerr << name << ": " << e.what() << "\n" << options << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace manitrack::app
