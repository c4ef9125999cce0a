#include "core/io/io_detail.hpp"

#include <sys/stat.h>
#include <cctype>
#include <fstream>

namespace graspxfer {
namespace io {
namespace detail {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string extension(const std::string& path) {
  const auto slash = path.find_last_of("/\\");
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return lower(path.substr(dot));
}

std::string read_all(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) fail(path, "no such file");
  if (S_ISDIR(st.st_mode)) fail(path, "is a directory, not a file");
  // A FIFO or device would block or never end.
  if (!S_ISREG(st.st_mode)) fail(path, "is not a regular file");
  if (static_cast<std::uint64_t>(st.st_size) > (std::uint64_t{4} << 30)) fail(path, "larger than 4 GiB");
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "cannot open for reading");
  std::string s;
  s.resize(static_cast<std::size_t>(st.st_size));
  if (!s.empty() && !f.read(&s[0], static_cast<std::streamsize>(s.size()))) fail(path, "read error");
  if (s.empty()) fail(path, "empty file");
  return s;
}

void check_writable(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  struct stat st{};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) fail(path, "directory '" + dir + "' does not exist");
}

}  // namespace detail
}  // namespace io
}  // namespace graspxfer
