#pragma once
// Scheduling of the live processes (serve, stream-client --realtime): on a
// shared machine a live process should preempt batch work (builds,
// training) instead of queueing behind it.
#include <iosfwd>

namespace omc::stream {

/// SCHED_FIFO priority of `serve --realtime`; stream-client's is one above,
/// so that its short sends and receives are not queued behind a 1.5 ms solve
/// when client and server share a core (the loopback benchmark).
inline constexpr int kServerRealtimePriority = 10;
inline constexpr int kClientRealtimePriority = 11;

/// Puts the calling thread (and the threads it starts afterwards) under
/// SCHED_FIFO `priority`. Needs CAP_SYS_NICE; without it the process runs on
/// at normal priority after one line on `log` naming `who`. Returns whether
/// it worked.
bool make_realtime(const char* who, int priority, std::ostream& log);

}  // namespace omc::stream
