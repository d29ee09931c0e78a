#pragma once
// Names that no other process can also choose, for files that many processes create side by side
// in one shared folder (staging folders, probe files, temporary reports): host name, PID and a
// random part. The PID alone is not enough on a cluster: pods, containers and nodes that start
// at once often get the same PID, and a shared volume sees all of them.
#include <string>

namespace haptic {

// This machine's host name, reduced to [A-Za-z0-9_-] (so it can go into a file name); "host"
// when it has none.
const std::string& host_name_for_files();

// "<host>.<pid>.<random>", fixed for the life of the process (the random part, 8 hex digits from
// the system's random source, is drawn once).
const std::string& instance_id();

// A fresh "<host>.<pid>.<random>" at each call, for temporary files one process may make several
// of at once.
std::string unique_name_part();

// Splits a name part made above into host and PID; false for anything else.
bool parse_instance_id(const std::string& id, std::string* host, long* pid);

}  // namespace haptic
