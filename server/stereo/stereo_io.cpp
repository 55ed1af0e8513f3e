#include "stereo/stereo_io.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stereo/disparity.h"

namespace rovdepth::stereo {
namespace {

// Larger PFM sides than this are refused before allocating: no stereo image comes near it, and a
// corrupt header must not make us reserve gigabytes.
constexpr int kMaxPfmSide = 1 << 15;

std::string Quote(const std::string& path) { return "'" + path + "'"; }

std::string TypeName(const cv::Mat& m) {
  return cv::typeToString(m.type()) + " " + std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

std::optional<std::string> CheckReadable(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Quote(path) + ": no such file";
  if (std::filesystem::is_directory(path, ec)) return Quote(path) + ": is a folder, not a file";
  return std::nullopt;
}

// cv::imread returns an empty Mat for undecodable files, and can throw for odd ones.
std::optional<std::string> ImreadChecked(const std::string& path, int flags, cv::Mat& image) {
  if (auto why = CheckReadable(path)) return why;
  try {
    image = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    return Quote(path) + ": OpenCV could not decode it (" + e.what() + ")";
  }
  if (image.empty()) return Quote(path) + ": not an image OpenCV can decode";
  return std::nullopt;
}

std::optional<std::string> CheckDisparityMap(const std::string& path, const cv::Mat& disparity) {
  if (disparity.empty() || disparity.type() != CV_32FC1) {
    return "cannot write " + Quote(path) + ": expected a non-empty CV_32FC1 disparity map, got " +
           (disparity.empty() ? std::string("an empty image") : TypeName(disparity));
  }
  return std::nullopt;
}

// Reads one whitespace-separated token of a PFM header.
bool ReadHeaderToken(std::istream& in, std::string& token) {
  token.clear();
  int c = in.get();
  while (c != EOF && std::isspace(c)) c = in.get();
  while (c != EOF && !std::isspace(c)) {
    token.push_back(static_cast<char>(c));
    if (token.size() > 64) return false;
    c = in.get();
  }
  // The single whitespace byte after the last token (the scale) separates header from data and
  // has been consumed here, as the format requires.
  return !token.empty();
}

std::optional<int> ParsePositiveInt(const std::string& text) {
  if (text.empty() || text.size() > 9) return std::nullopt;
  for (char c : text) {
    if (c < '0' || c > '9') return std::nullopt;
  }
  const int value = std::stoi(text);
  if (value <= 0) return std::nullopt;
  return value;
}

std::optional<double> ParseDouble(const std::string& text) {
  std::istringstream in(text);
  double value = 0;
  in >> value;
  if (in.fail() || !in.eof()) return std::nullopt;
  return value;
}

std::string Trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

using Manifest = std::map<std::string, std::string>;

std::optional<std::string> ReadManifest(const std::string& path, Manifest& manifest) {
  if (auto why = CheckReadable(path)) return why;
  std::ifstream in(path);
  if (!in) return Quote(path) + ": cannot be opened";
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const std::string trimmed = Trim(line);
    if (trimmed.empty() || trimmed[0] == '#') continue;
    const auto equals = trimmed.find('=');
    if (equals == std::string::npos) {
      return Quote(path) + " line " + std::to_string(line_number) +
             ": expected 'key = value', got '" + trimmed + "'";
    }
    manifest[Trim(trimmed.substr(0, equals))] = Trim(trimmed.substr(equals + 1));
  }
  return std::nullopt;
}

std::optional<std::string> ParseEncoding(const std::string& manifest_path, const Manifest& m,
                                         GroundTruthEncoding& encoding) {
  const auto value = [&](const char* key) {
    const auto it = m.find(key);
    return it == m.end() ? std::string() : it->second;
  };
  const std::string format = value("gt_format");
  if (format == "png8") {
    encoding.format = GroundTruthEncoding::Format::kPng8;
  } else if (format == "png16") {
    encoding.format = GroundTruthEncoding::Format::kPng16;
  } else if (format == "pfm") {
    encoding.format = GroundTruthEncoding::Format::kPfm;
  } else {
    return Quote(manifest_path) + ": gt_format = '" + format + "', expected png8, png16 or pfm";
  }
  const std::string scale_text = value("gt_scale");
  const auto scale = scale_text.empty() ? std::optional<double>(1.0) : ParseDouble(scale_text);
  if (!scale || !(*scale > 0) || !std::isfinite(*scale)) {
    return Quote(manifest_path) + ": gt_scale = '" + scale_text + "', expected a positive number";
  }
  encoding.scale = *scale;
  const std::string invalid = value("gt_invalid");
  if (invalid == "0") {
    encoding.invalid = GroundTruthEncoding::Invalid::kZero;
  } else if (invalid == "inf") {
    encoding.invalid = GroundTruthEncoding::Invalid::kInfinity;
  } else if (invalid == "none") {
    encoding.invalid = GroundTruthEncoding::Invalid::kNone;
  } else if (invalid.empty()) {
    // The datasets' own convention when the manifest does not say.
    encoding.invalid = encoding.format == GroundTruthEncoding::Format::kPfm
                           ? GroundTruthEncoding::Invalid::kInfinity
                           : GroundTruthEncoding::Invalid::kZero;
  } else {
    return Quote(manifest_path) + ": gt_invalid = '" + invalid + "', expected 0, inf or none";
  }
  return std::nullopt;
}

float LargestValidDisparity(const cv::Mat& disparity) {
  float largest = 0;
  for (int v = 0; v < disparity.rows; ++v) {
    const float* row = disparity.ptr<float>(v);
    for (int u = 0; u < disparity.cols; ++u) {
      if (IsValidDisparity(row[u])) largest = std::max(largest, row[u]);
    }
  }
  return largest;
}

int DispMaxFromGroundTruth(const cv::Mat& gt) {
  constexpr int kSmallestRange = 64;
  if (gt.empty()) return kSmallestRange;
  // A 10 % margin over the largest true disparity, as a matcher would be configured without
  // knowing the exact answer.
  // (The small subtraction keeps 1.1 x 100 at 110 despite rounding.)
  const int with_margin = static_cast<int>(std::ceil(1.1 * LargestValidDisparity(gt) - 1e-9));
  return std::max(kSmallestRange, with_margin);
}

std::optional<std::string> CheckSameSize(const std::string& what, const cv::Mat& image,
                                         const std::string& path, const cv::Size& expected) {
  if (image.size() == expected) return std::nullopt;
  return Quote(path) + ": " + what + " is " + std::to_string(image.cols) + "x" +
         std::to_string(image.rows) + ", expected the left image's " +
         std::to_string(expected.width) + "x" + std::to_string(expected.height);
}

// The PFM parser behind ReadPfm and ReadPfmFromMemory; `path` names the input in messages.
std::optional<std::string> ReadPfmStream(std::istream& in, const std::string& path,
                                         cv::Mat& image) {
  std::string magic, width_text, height_text, scale_text;
  if (!ReadHeaderToken(in, magic) || (magic != "Pf" && magic != "PF")) {
    return Quote(path) + ": not a PFM file (expected the header to start with 'Pf')";
  }
  if (magic == "PF") {
    return Quote(path) + ": colour PFM ('PF'), expected a single-channel disparity map ('Pf')";
  }
  if (!ReadHeaderToken(in, width_text) || !ReadHeaderToken(in, height_text) ||
      !ReadHeaderToken(in, scale_text)) {
    return Quote(path) + ": PFM header ends early (expected 'Pf', width, height and scale)";
  }
  const auto width = ParsePositiveInt(width_text);
  const auto height = ParsePositiveInt(height_text);
  if (!width || !height || *width > kMaxPfmSide || *height > kMaxPfmSide) {
    return Quote(path) + ": PFM size '" + width_text + " " + height_text +
           "', expected two integers in 1 .. " + std::to_string(kMaxPfmSide);
  }
  const auto scale = ParseDouble(scale_text);
  if (!scale || *scale == 0 || !std::isfinite(*scale)) {
    return Quote(path) + ": PFM scale '" + scale_text +
           "', expected a non-zero number (negative = little-endian)";
  }
  const bool file_little_endian = *scale < 0;
  const size_t row_bytes = static_cast<size_t>(*width) * sizeof(float);
  const auto ends_early = [&](size_t held) {
    return Quote(path) + ": PFM data ends early: expected " + std::to_string(*width) + "x" +
           std::to_string(*height) + " float32 values (" +
           std::to_string(row_bytes * static_cast<size_t>(*height)) + " bytes), file holds " +
           std::to_string(held);
  };
  // The sizes alone allow 4 GiB: a header must not make us reserve more than the data holds.
  if (!in) return ends_early(0);  // the header reached the end of the input
  const std::streampos data_start = in.tellg();
  if (data_start != std::streampos(-1) && in.seekg(0, std::ios::end)) {
    const auto held = static_cast<size_t>(in.tellg() - data_start);
    in.seekg(data_start);
    if (held < row_bytes * static_cast<size_t>(*height)) return ends_early(held);
  }
  in.clear();
  cv::Mat loaded(*height, *width, CV_32FC1);
  // PFM stores the bottom row first.
  for (int stored_row = 0; stored_row < *height; ++stored_row) {
    char* row = reinterpret_cast<char*>(loaded.ptr<float>(*height - 1 - stored_row));
    in.read(row, static_cast<std::streamsize>(row_bytes));
    if (static_cast<size_t>(in.gcount()) != row_bytes) {
      return ends_early(stored_row * row_bytes + static_cast<size_t>(in.gcount()));
    }
  }
  const bool host_little_endian = std::endian::native == std::endian::little;
  if (file_little_endian != host_little_endian) {
    for (int v = 0; v < loaded.rows; ++v) {
      uint32_t* row = loaded.ptr<uint32_t>(v);
      for (int u = 0; u < loaded.cols; ++u) row[u] = __builtin_bswap32(row[u]);
    }
  }
  image = loaded;
  return std::nullopt;
}

}  // namespace

std::optional<std::string> ReadPfm(const std::string& path, cv::Mat& image) {
  if (auto why = CheckReadable(path)) return why;
  std::ifstream in(path, std::ios::binary);
  if (!in) return Quote(path) + ": cannot be opened";
  return ReadPfmStream(in, path, image);
}

std::optional<std::string> ReadPfmFromMemory(std::string_view bytes, const std::string& name,
                                             cv::Mat& image) {
  std::istringstream in(std::string(bytes), std::ios::binary);
  return ReadPfmStream(in, name, image);
}

std::optional<std::string> WritePfmDisparity(const std::string& path, const cv::Mat& disparity) {
  if (auto why = CheckDisparityMap(path, disparity)) return why;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return "cannot write " + Quote(path) + ": the file cannot be created";
  out << "Pf\n" << disparity.cols << " " << disparity.rows << "\n-1.0\n";
  static_assert(std::endian::native == std::endian::little,
                "PFM is written little-endian (scale -1) straight from memory");
  std::vector<float> row(static_cast<size_t>(disparity.cols));
  const float infinity = std::numeric_limits<float>::infinity();
  for (int v = disparity.rows - 1; v >= 0; --v) {
    const float* in = disparity.ptr<float>(v);
    for (int u = 0; u < disparity.cols; ++u) {
      row[static_cast<size_t>(u)] =
          IsValidDisparity(in[u]) && std::isfinite(in[u]) ? in[u] : infinity;
    }
    out.write(reinterpret_cast<const char*>(row.data()),
              static_cast<std::streamsize>(row.size() * sizeof(float)));
  }
  out.close();
  if (!out) return "cannot write " + Quote(path) + ": writing failed (disk full?)";
  return std::nullopt;
}

std::optional<std::string> WritePng16Disparity(const std::string& path, const cv::Mat& disparity) {
  if (auto why = CheckDisparityMap(path, disparity)) return why;
  cv::Mat encoded(disparity.size(), CV_16UC1);
  for (int v = 0; v < disparity.rows; ++v) {
    const float* in = disparity.ptr<float>(v);
    uint16_t* out = encoded.ptr<uint16_t>(v);
    for (int u = 0; u < disparity.cols; ++u) {
      if (!IsValidDisparity(in[u]) || !std::isfinite(in[u])) {
        out[u] = 0;
      } else {
        const double scaled = std::round(static_cast<double>(in[u]) * 256.0);
        out[u] = static_cast<uint16_t>(std::clamp(scaled, 1.0, 65535.0));
      }
    }
  }
  const auto extension = std::filesystem::path(path).extension().string();
  if (extension != ".png" && extension != ".PNG") {
    return "cannot write " + Quote(path) + ": a PNG16 disparity file must end in .png";
  }
  bool written = false;
  try {
    written = cv::imwrite(path, encoded);
  } catch (const cv::Exception& e) {
    return "cannot write " + Quote(path) + ": " + e.what();
  }
  if (!written) return "cannot write " + Quote(path) + ": OpenCV could not write the PNG";
  return std::nullopt;
}

namespace {

// Ground truth as stored (the decoded PNG, or the PFM's values) to a disparity map.
std::optional<std::string> GroundTruthFromStored(cv::Mat stored, const std::string& path,
                                                 const GroundTruthEncoding& encoding,
                                                 cv::Mat& disparity) {
  if (encoding.format != GroundTruthEncoding::Format::kPfm) {
    const int expected = encoding.format == GroundTruthEncoding::Format::kPng8 ? CV_8UC1 : CV_16UC1;
    if (stored.type() != expected) {
      return Quote(path) + ": ground truth is " + TypeName(stored) + ", expected " +
             cv::typeToString(expected) + " (" +
             (expected == CV_8UC1 ? "8-bit grey PNG" : "16-bit grey PNG") + ")";
    }
    stored.convertTo(stored, CV_32FC1);
  }
  const float scale = static_cast<float>(encoding.scale);
  cv::Mat result(stored.size(), CV_32FC1);
  for (int v = 0; v < stored.rows; ++v) {
    const float* in = stored.ptr<float>(v);
    float* out = result.ptr<float>(v);
    for (int u = 0; u < stored.cols; ++u) {
      const float value = in[u];
      bool valid = std::isfinite(value) && value >= 0;
      if (encoding.invalid == GroundTruthEncoding::Invalid::kZero && value == 0) valid = false;
      out[u] = valid ? value / scale : kInvalidDisparity;
    }
  }
  disparity = result;
  return std::nullopt;
}

std::optional<std::string> CheckScale(const std::string& path,
                                      const GroundTruthEncoding& encoding) {
  if (!(encoding.scale > 0) || !std::isfinite(encoding.scale)) {
    return Quote(path) + ": ground-truth scale " + std::to_string(encoding.scale) +
           " must be positive";
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> ReadGroundTruth(const std::string& path,
                                           const GroundTruthEncoding& encoding,
                                           cv::Mat& disparity) {
  if (auto why = CheckScale(path, encoding)) return why;
  cv::Mat stored;
  if (encoding.format == GroundTruthEncoding::Format::kPfm) {
    if (auto why = ReadPfm(path, stored)) return why;
  } else {
    if (auto why = ImreadChecked(path, cv::IMREAD_UNCHANGED, stored)) return why;
  }
  return GroundTruthFromStored(std::move(stored), path, encoding, disparity);
}

std::optional<std::string> DecodeGroundTruth(std::string_view bytes, const std::string& name,
                                             const GroundTruthEncoding& encoding,
                                             cv::Mat& disparity) {
  if (auto why = CheckScale(name, encoding)) return why;
  cv::Mat stored;
  if (encoding.format == GroundTruthEncoding::Format::kPfm) {
    if (auto why = ReadPfmFromMemory(bytes, name, stored)) return why;
  } else {
    if (bytes.empty()) return Quote(name) + ": not an image OpenCV can decode";
    // imdecode only reads the buffer; the Mat header over it just lacks a const constructor.
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                         const_cast<char*>(bytes.data()));
    try {
      stored = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
      return Quote(name) + ": OpenCV could not decode it (" + e.what() + ")";
    }
    if (stored.empty()) return Quote(name) + ": not an image OpenCV can decode";
  }
  return GroundTruthFromStored(std::move(stored), name, encoding, disparity);
}

std::optional<std::string> ReadMask(const std::string& path, MaskEncoding encoding, cv::Mat& mask) {
  cv::Mat stored;
  if (auto why = ImreadChecked(path, cv::IMREAD_UNCHANGED, stored)) return why;
  if (stored.depth() != CV_8U || (stored.channels() != 1 && stored.channels() != 3)) {
    return Quote(path) + ": mask is " + TypeName(stored) + ", expected an 8-bit grey PNG";
  }
  if (stored.channels() == 3) {
    // Some masks (Middlebury 2003 nonocc.png) are grey values stored as RGB.
    std::vector<cv::Mat> planes;
    cv::split(stored, planes);
    if (cv::countNonZero(planes[0] != planes[1]) != 0 ||
        cv::countNonZero(planes[0] != planes[2]) != 0) {
      return Quote(path) + ": mask is a colour image, expected grey values";
    }
    stored = planes[0];
  }
  cv::Mat result(stored.size(), CV_8UC1);
  for (int v = 0; v < stored.rows; ++v) {
    const uint8_t* in = stored.ptr<uint8_t>(v);
    uint8_t* out = result.ptr<uint8_t>(v);
    for (int u = 0; u < stored.cols; ++u) {
      bool evaluate = false;
      switch (encoding) {
        case MaskEncoding::kEvaluateWhere255:
          evaluate = in[u] == 255;
          break;
        case MaskEncoding::kEvaluateWhereNonZero:
          evaluate = in[u] != 0;
          break;
        case MaskEncoding::kSkipWhere255:
          evaluate = in[u] != 255;
          break;
      }
      out[u] = evaluate ? 255 : 0;
    }
  }
  mask = result;
  return std::nullopt;
}

std::optional<std::string> ReadGrey8(const std::string& path, cv::Mat& image) {
  cv::Mat stored;
  if (auto why = ImreadChecked(path, cv::IMREAD_UNCHANGED, stored)) return why;
  if (stored.depth() == CV_16U) {
    stored.convertTo(stored, CV_8U, 1.0 / 256.0);
  } else if (stored.depth() != CV_8U) {
    return Quote(path) + ": image is " + TypeName(stored) + ", expected 8- or 16-bit pixels";
  }
  switch (stored.channels()) {
    case 1:
      image = stored;
      break;
    case 3:
      cv::cvtColor(stored, image, cv::COLOR_BGR2GRAY);
      break;
    case 4:
      cv::cvtColor(stored, image, cv::COLOR_BGRA2GRAY);
      break;
    default:
      return Quote(path) + ": image has " + std::to_string(stored.channels()) +
             " channels, expected grey, BGR or BGRA";
  }
  return std::nullopt;
}

std::optional<std::string> LoadScene(const std::string& folder, StereoScene& scene) {
  const std::filesystem::path root(folder);
  const std::string manifest_path = (root / "scene.txt").string();
  Manifest manifest;
  if (auto why = ReadManifest(manifest_path, manifest)) return why;
  const auto value = [&](const char* key) {
    const auto it = manifest.find(key);
    return it == manifest.end() ? std::string() : it->second;
  };
  StereoScene loaded;
  loaded.folder = folder;
  loaded.name = value("name").empty() ? root.filename().string() : value("name");
  for (const char* key : {"left", "right"}) {
    if (value(key).empty()) return Quote(manifest_path) + ": no '" + std::string(key) + "' key";
  }
  const std::string left_path = (root / value("left")).string();
  const std::string right_path = (root / value("right")).string();
  if (auto why = ReadGrey8(left_path, loaded.left)) return why;
  if (auto why = ReadGrey8(right_path, loaded.right)) return why;
  if (auto why = CheckSameSize("right image", loaded.right, right_path, loaded.left.size())) {
    return why;
  }

  const std::string format = value("gt_format");
  if (!value("gt_left").empty() && !format.empty() && format != "none") {
    GroundTruthEncoding encoding;
    if (auto why = ParseEncoding(manifest_path, manifest, encoding)) return why;
    const std::string gt_path = (root / value("gt_left")).string();
    if (auto why = ReadGroundTruth(gt_path, encoding, loaded.gt)) return why;
    if (auto why = CheckSameSize("ground truth", loaded.gt, gt_path, loaded.left.size())) {
      return why;
    }
    // Non-occluded pixels: Middlebury's nonocc / mask0nocc, or Scene Flow's occlusion map.
    std::string mask_file;
    MaskEncoding mask_encoding = MaskEncoding::kEvaluateWhere255;
    if (!value("mask_nonocc").empty()) {
      mask_file = value("mask_nonocc");
      loaded.mask_kind = "non-occluded (" + mask_file + " = 255)";
    } else if (!value("mask_occ").empty()) {
      mask_file = value("mask_occ");
      mask_encoding = MaskEncoding::kSkipWhere255;
      loaded.mask_kind = "not occluded (" + mask_file + " != 255)";
    }
    if (!mask_file.empty()) {
      const std::string mask_path = (root / mask_file).string();
      if (auto why = ReadMask(mask_path, mask_encoding, loaded.mask)) return why;
      if (auto why = CheckSameSize("mask", loaded.mask, mask_path, loaded.left.size())) {
        return why;
      }
    }
  }

  const std::string ndisp_text = value("ndisp");
  if (!ndisp_text.empty()) {
    const auto ndisp = ParsePositiveInt(ndisp_text);
    if (!ndisp || *ndisp < 2 || *ndisp > 1024) {
      return Quote(manifest_path) + ": ndisp = '" + ndisp_text + "', expected 2 .. 1024";
    }
    loaded.disp_max = *ndisp - 1;  // the search covers 0 .. ndisp - 1
  } else {
    loaded.disp_max = DispMaxFromGroundTruth(loaded.gt);
  }
  scene = std::move(loaded);
  return std::nullopt;
}

std::optional<std::string> LoadOpencvDocAloe(const std::string& folder, StereoScene& scene) {
  const std::filesystem::path root(folder);
  StereoScene loaded;
  loaded.name = "aloe_opencv_doc";
  loaded.folder = folder;
  const std::string left_path = (root / "aloeL.jpg").string();
  const std::string right_path = (root / "aloeR.jpg").string();
  const std::string gt_path = (root / "aloeGT.png").string();
  if (auto why = ReadGrey8(left_path, loaded.left)) return why;
  if (auto why = ReadGrey8(right_path, loaded.right)) return why;
  if (auto why = CheckSameSize("right image", loaded.right, right_path, loaded.left.size())) {
    return why;
  }
  const GroundTruthEncoding encoding{GroundTruthEncoding::Format::kPng8, 1.0,
                                     GroundTruthEncoding::Invalid::kZero};
  if (auto why = ReadGroundTruth(gt_path, encoding, loaded.gt)) return why;
  if (auto why = CheckSameSize("ground truth", loaded.gt, gt_path, loaded.left.size())) {
    return why;
  }
  loaded.disp_max = 255;
  scene = std::move(loaded);
  return std::nullopt;
}

}  // namespace rovdepth::stereo
