#include "net/static_files.h"

#include <climits>
#include <cstdlib>
#include <memory>

#include <sys/stat.h>

namespace rovdepth::net {
namespace {

HttpError BadPath(std::string_view why) {
  return {400, "bad_path", std::string("refused path: ") + std::string(why)};
}

HttpError NotFound(std::string_view relative_path) {
  return {404, "not_found", "no file /" + std::string(relative_path.substr(0, 200))};
}

bool IsForbiddenByte(unsigned char c) { return c < 0x20 || c == 0x7f || c == '\\' || c == '%'; }

// True when `inner` is `root` itself or below it; both canonical.
bool IsInside(const std::string& root, const std::string& inner) {
  if (inner.compare(0, root.size(), root) != 0) return false;
  return inner.size() == root.size() || root == "/" || inner[root.size()] == '/';
}

}  // namespace

std::variant<std::filesystem::path, HttpError> ResolveFileUnder(
    const std::filesystem::path& canonical_root, std::string_view relative_path) {
  for (unsigned char c : relative_path)
    if (IsForbiddenByte(c)) return BadPath("control byte, backslash or '%' in the path");
  if (!relative_path.empty() && relative_path.front() == '/')
    return BadPath("absolute path or empty segment");

  std::string path(relative_path);
  if (path.empty() || path.back() == '/') path += "index.html";

  // Segment by segment: nothing empty, no dot segments, no hidden names.
  size_t begin = 0;
  while (begin <= path.size()) {
    size_t end = path.find('/', begin);
    if (end == std::string::npos) end = path.size();
    std::string_view segment(path.data() + begin, end - begin);
    if (segment.empty()) return BadPath("empty segment");
    if (segment == "." || segment == "..") return BadPath("dot segment");
    if (segment.front() == '.') return NotFound(relative_path);
    begin = end + 1;
  }

  const std::filesystem::path candidate = canonical_root / path;
  // realpath resolves every symlink: a link that points outside the root fails the prefix test.
  std::unique_ptr<char, decltype(&std::free)> resolved(::realpath(candidate.c_str(), nullptr),
                                                       &std::free);
  if (!resolved) return NotFound(relative_path);
  const std::string resolved_path(resolved.get());
  if (!IsInside(canonical_root.string(), resolved_path)) return NotFound(relative_path);
  struct stat info {};
  if (::stat(resolved_path.c_str(), &info) != 0 || !S_ISREG(info.st_mode))
    return NotFound(relative_path);
  return std::filesystem::path(resolved_path);
}

std::string_view ContentTypeFor(const std::filesystem::path& file) {
  struct Entry {
    std::string_view extension, type;
  };
  static constexpr Entry kTypes[] = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".map", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},
      {".ico", "image/x-icon"},
      {".txt", "text/plain; charset=utf-8"},
      {".wasm", "application/wasm"},
  };
  std::string extension = file.extension().string();
  for (char& c : extension)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  for (const Entry& entry : kTypes)
    if (entry.extension == extension) return entry.type;
  return "application/octet-stream";
}

}  // namespace rovdepth::net
