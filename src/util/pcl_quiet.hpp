// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the library: PCL prints its own warnings and errors on stderr ("Can not select 0 unique points
// out of 2!", ...). Our functions report the same conditions through their results and InputErrors, so
// PCL is kept quiet while they run, and the caller's PCL verbosity is restored afterwards.
#include <pcl/console/print.h>

namespace spherenet {

class PclQuiet {
 public:
  PclQuiet() : previous_(pcl::console::getVerbosityLevel()) { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~PclQuiet() { pcl::console::setVerbosityLevel(previous_); }
  PclQuiet(const PclQuiet&) = delete;
  PclQuiet& operator=(const PclQuiet&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL previous_;
};

}  // namespace spherenet
