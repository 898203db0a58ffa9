// Telling a pseudo-terminal link that a killed aumer-firmware left behind from a live one. aumer-firmware
// opens its pty, then makes the link; once it is gone (kill -KILL leaves the link), the kernel hands the
// pty's number to the next pty opened, a terminal or an SSH session, which the link then names.
#pragma once

#include <string>

namespace aumer::firmware {

// A pty made this long after the link that names it is not the one the link was made for. The slack covers
// filesystems that keep link times in whole seconds (ext2/3, small ext4 inodes), and a pty whose mode is set
// just after its link (socat's perm-late); a firmware killed within it is not caught. (Review: compared
// exactly, a link on a whole-second filesystem read as older than its own pty.)
inline constexpr long kLinkSlackS = 2;

// The last symbolic link on the way from `path` to what it names (`path` itself, or the link it points to
// when that is a link too, …); empty when `path` is not a link.
std::string last_link(const std::string& path);

// Why the pty `path` reaches through its last link is not the link's, or empty when it may be: no live
// aumer-firmware holds the link's lock, and the pty is newer than that link by more than kLinkSlackS.
// `check_lock` false: for the instance that holds the lock itself.
std::string stale_pty_link(const std::string& path, bool check_lock = true);

// The lock file a serving aumer-firmware holds (flock) beside its link: LINK.lock. The kernel drops it when
// the process dies, kill -KILL too.
std::string link_lock_path(const std::string& link);

// Whether a live aumer-firmware holds `link`'s lock (tested with a shared lock, let go at once).
bool link_held_by_firmware(const std::string& link);

// Whether `device` is a UNIX 98 pty slave (/dev/pts/N: majors 136–143).
bool is_pty_slave(unsigned long long device);

}  // namespace aumer::firmware
