// csc-teleop — where a trial file may load code from.
//
// A trial file names shared libraries: device drivers (`type: plugin`, `plugin:`) and the
// vendor libraries the in-tree drivers open (`library:`). Loading one runs its code, so a
// trial file someone else wrote must not choose an arbitrary file. A library named by path
// (anything with a '/') is loaded only from a driver directory: those of
// $CSC_DEVICE_PLUGIN_PATH and the installed driver directory. The opt-in for another
// directory is the environment of the user who runs the tools (adding it to
// $CSC_DEVICE_PLUGIN_PATH), never a key of the trial file itself. Names without a '/' are
// searched by the loaders as before (driver directories, then the dynamic linker's path).
#pragma once

#include <string>
#include <vector>

namespace csc::device {

/// The driver directories, in search order: those of $CSC_DEVICE_PLUGIN_PATH (colon-separated),
/// then <directory of the executable>/../lib/csc_teleop/devices (the build tree and an install
/// prefix have the same layout).
std::vector<std::string> device_plugin_search_path();

/// "" when `file` (a library path from a trial file, absolute or relative to the working
/// directory) lies inside a driver directory once symbolic links are resolved; else why it is
/// refused: the file, the directories and how to trust another directory.
std::string untrusted_library_reason(const std::string& file);

}  // namespace csc::device
