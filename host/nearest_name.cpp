#include "host/nearest_name.h"

#include <algorithm>
#include <cctype>

namespace haptic {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Optimal string alignment distance (Damerau-Levenshtein without repeated edits of a substring).
size_t edit_distance(const std::string& a, const std::string& b) {
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<size_t>> d(n + 1, std::vector<size_t>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (size_t i = 1; i <= n; ++i)
    for (size_t j = 1; j <= m; ++j) {
      const size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

}  // namespace

std::string nearest_name(const std::string& name, const std::vector<std::string>& known) {
  const std::string x = lower(name);
  std::string best;
  const size_t reach = std::max<size_t>(2, x.size() / 3);  // the farthest a suggestion may be
  size_t best_d = reach + 1;
  for (const std::string& k : known) {
    const std::string y = lower(k);
    size_t d = edit_distance(x, y);
    // A name that is a prefix of a known one ("--vid" for "--video") is close whatever its length,
    // but no closer than the reach: a nearer name still wins ("camera_pose" is "camera_poses",
    // not "camera_poses_format").
    if (d > reach && y.size() > x.size() && x.size() >= 3 && y.compare(0, x.size(), x) == 0) d = reach;
    if (d < best_d) best_d = d, best = k;
  }
  return best;
}

std::string unknown_name_message(const std::string& what, const std::string& name,
                                 const std::vector<std::string>& known) {
  std::string list;
  for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
  const std::string near = nearest_name(name, known);
  std::string msg = "unknown " + what + " \"" + name + "\" (";
  if (!near.empty()) msg += "did you mean \"" + near + "\"? ";
  return msg + "known: " + list + ")";
}

}  // namespace haptic
