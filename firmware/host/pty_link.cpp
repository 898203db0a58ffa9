// See pty_link.h.
#include "firmware/host/pty_link.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <filesystem>

namespace aumer::firmware {

bool is_pty_slave(unsigned long long device) {
  return major(static_cast<dev_t>(device)) >= 136 && major(static_cast<dev_t>(device)) <= 143;
}

std::string link_lock_path(const std::string& link) {
  return link + ".lock";
}

bool link_held_by_firmware(const std::string& link) {
  const int fd = ::open(link_lock_path(link).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool held = flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  ::close(fd);  // lets go of the shared lock if it was taken
  return held;
}

std::string last_link(const std::string& path) {
  std::string link;
  std::string at = path;
  for (int hops = 0; hops < 40; ++hops) {  // the kernel's own limit on a chain of links
    struct stat st {};
    if (lstat(at.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) break;
    link = at;
    char target[PATH_MAX];
    const ssize_t n = readlink(at.c_str(), target, sizeof target - 1);
    if (n <= 0) break;
    const std::filesystem::path next(std::string(target, static_cast<std::size_t>(n)));
    at = next.is_absolute() ? next.string() : (std::filesystem::path(at).parent_path() / next).string();
  }
  return link;
}

std::string stale_pty_link(const std::string& path, bool check_lock) {
  const std::string link = last_link(path);
  struct stat link_stat {};
  struct stat device {};
  if (link.empty() || lstat(link.c_str(), &link_stat) != 0 || stat(path.c_str(), &device) != 0 ||
      !S_ISCHR(device.st_mode) || !is_pty_slave(device.st_rdev))
    return {};
  if (device.st_ctim.tv_sec <= link_stat.st_ctim.tv_sec + kLinkSlackS ||
      (check_lock && link_held_by_firmware(link)))
    return {};
  char resolved[PATH_MAX];
  const std::string pty = realpath(path.c_str(), resolved) ? std::string(resolved) : "its pty";
  return (link == path ? path : path + " (through " + link + ")") + " points at " + pty +
         ", a pseudo-terminal made " + std::to_string(device.st_ctim.tv_sec - link_stat.st_ctim.tv_sec) +
         " s after the link: most likely the program that made the link is gone and the number is another "
         "program's now";
}

}  // namespace aumer::firmware
