#include "apps/resources.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>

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
  if (args.empty()) return 127;
  std::vector<std::string> copy = args;  // posix_spawn takes char* const[]
  std::vector<char*> argv;
  for (auto& s : copy) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (quiet_stdout) posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return 127;
  int status = 0;
  while (waitpid(pid, &status, 0) != pid)
    if (errno != EINTR) return 127;
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 127;
}

int run_python(const std::string& script, const std::vector<std::string>& args, bool quiet_stdout) {
  std::vector<std::string> argv = {"/usr/bin/python3", script};
  argv.insert(argv.end(), args.begin(), args.end());
  return run_program(argv, quiet_stdout);
}

}  // namespace radar::app
