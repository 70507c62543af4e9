#include "apps/resources.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "libradar/base/errors.h"

extern char** environ;

namespace radar::app {

std::string share_path(const std::string& relative) {
  namespace fs = std::filesystem;
  const char* env = std::getenv("RADAR_DATA_DIR");
  std::error_code ec;
  const fs::path dir = env && *env ? fs::path(env) : fs::read_symlink("/proc/self/exe", ec).parent_path().parent_path() / "share" / "radar";
  const fs::path p = dir / relative;
  if (!fs::exists(p))
    throw DataError(p.string(), std::string("not found: the toolkit's data is installed in <prefix>/share/radar beside "
                                            "<prefix>/bin/radar (or set RADAR_DATA_DIR)"));
  return p.string();
}

int run_program(const std::vector<std::string>& args, bool quiet_stdout) {
  RunOptions opt;
  opt.quiet_stdout = quiet_stdout;
  return run_program(args, opt);
}

int run_program(const std::vector<std::string>& args, const RunOptions& opt) {
  if (args.empty()) return 127;
  std::vector<std::string> copy = args;  // posix_spawn takes char* const[]
  std::vector<char*> argv;
  for (auto& s : copy) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!opt.stdout_path.empty())
    posix_spawn_file_actions_addopen(&actions, 1, opt.stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644),
        posix_spawn_file_actions_adddup2(&actions, 1, 2);
  else if (opt.quiet_stdout)
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  if (!opt.directory.empty()) posix_spawn_file_actions_addchdir_np(&actions, opt.directory.c_str());
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return 127;
  int status = 0;
  for (;;) {  // polled rather than blocking, so that `poll` runs while it works
    const pid_t r = waitpid(pid, &status, opt.poll ? WNOHANG : 0);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) return 127;
    if (r == 0) {
      opt.poll();
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 127;
}

int run_python(const std::string& script, const std::vector<std::string>& args, bool quiet_stdout) {
  std::vector<std::string> argv = {"/usr/bin/python3", script};
  argv.insert(argv.end(), args.begin(), args.end());
  return run_program(argv, quiet_stdout);
}

}  // namespace radar::app
