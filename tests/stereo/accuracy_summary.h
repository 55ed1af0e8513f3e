#pragma once
// Which scenes an accuracy summary covers, and whether its medians may be judged: a median over
// part of the set is a different statistic (over aloe alone it is aloe's figure), so medians are
// checked against their limits only when every listed scene was evaluated. A clone without the
// shared stereo data reports "1 of 13 scenes checked" and skips the verdict; CI, which has the
// data, judges all of them.

#include <string>
#include <vector>

namespace rovdepth::stereo::testing {

struct SceneCoverage {
  std::vector<std::string> checked;  // evaluated
  std::vector<std::string> missing;  // listed, but their files are not here

  size_t listed() const { return checked.size() + missing.size(); }
  // Every listed scene was evaluated (and there was at least one).
  bool complete() const { return missing.empty() && !checked.empty(); }
  // "N of M scenes checked", with the missing ones named.
  std::string Describe() const {
    std::string text = std::to_string(checked.size()) + " of " + std::to_string(listed()) +
                       (listed() == 1 ? " scene" : " scenes") + " checked";
    for (size_t i = 0; i < missing.size(); ++i)
      text += (i == 0 ? "; missing: " : ", ") + missing[i];
    return text;
  }
};

}  // namespace rovdepth::stereo::testing
