#pragma once
// Mapping request paths to files inside a served folder, refusing every way out of it.

#include <filesystem>
#include <string>
#include <string_view>
#include <variant>

namespace rovdepth::net {

// A refusal as an HTTP status plus the error envelope's code and message.
struct HttpError {
  int status = 500;
  std::string code;
  std::string message;
};

// The regular file that `relative_path` names inside `canonical_root` (a folder path already
// made canonical with realpath). `relative_path` is the request path after the route prefix,
// as lws hands it over: percent-decoded and with dot segments collapsed (lws 4.1 does both while
// parsing). This check does not rely on that and refuses on its own:
//   400 bad_path  - NUL, control bytes, backslash, '%' (a second encoding layer), a leading '/'
//                   (absolute path or "//"), empty, "." or ".." segments;
//   404 not_found - hidden (dot-prefixed) names, missing files, folders, and anything whose
//                   realpath (symlinks resolved) is not inside `canonical_root`.
// An empty path or one ending in '/' means that folder's index.html.
std::variant<std::filesystem::path, HttpError> ResolveFileUnder(
    const std::filesystem::path& canonical_root, std::string_view relative_path);

// Content-Type for a file by its extension (case-insensitive); application/octet-stream for
// unknown ones. Text types carry charset=utf-8.
std::string_view ContentTypeFor(const std::filesystem::path& file);

}  // namespace rovdepth::net
