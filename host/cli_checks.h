#pragma once
// Option-value checks with plain messages, for every command. CLI11's own PositiveNumber and
// NonNegativeNumber print the float limits in full ("Value 0 not in range 0.000000 to
// 1797693134862315708145...", 300 digits; issue 15).
#include <CLI/CLI.hpp>

#include <string>

namespace haptic {

// A finite number, > 0 when `positive`; `what` says what it is ("a focal length in pixels").
CLI::Validator finite_number(bool positive, const std::string& what);

// A whole number in lo..hi; `expected` is the message's expectation ("1..30 frames per window").
CLI::Validator whole_number(long lo, long hi, const std::string& expected, const std::string& label = "INT");

// --video-size: 0 (the video's own size) or 16..16384 pixels (run's overlay.mp4, detect.mp4).
CLI::Validator video_size_check();

// A fraction in (0, 1] (--min-track-frames).
CLI::Validator fraction_check(const std::string& what);

}  // namespace haptic
