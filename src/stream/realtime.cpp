#include "openmocap/stream/realtime.hpp"

#include <sched.h>

#include <cerrno>
#include <cstring>
#include <ostream>

namespace omc::stream {

bool make_realtime(const char* who, int priority, std::ostream& log) {
  sched_param p{};
  p.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &p) == 0) return true;
  log << who << ": --realtime: " << std::strerror(errno) << " (running with normal priority)\n";
  return false;
}

}  // namespace omc::stream
