// csc-teleop — the transport's names for the stream sample (seam/sample.hpp): the plain value
// every hand-off buffer carries lives a layer below the transport, so a law can fill one
// without depending on it.
#pragma once

#include "seam/sample.hpp"

namespace csc::transport {

using seam::kMaxValues;
using seam::Sample;
using seam::SampleHeader;
using seam::StreamKind;

}  // namespace csc::transport
