#pragma once
// `roadlux bench codec`, and the typical state message that the other benchmarks send.

#include <cstdint>

#include "roadlux/v1/envelope.pb.h"

namespace CLI {
class App;
}

namespace roadlux::protocol {

// A FrameState envelope as a simulator streams it: pose, sun, dry road, two low-beam lamps and
// eight oncoming vehicles with their lamps on.
v1::Envelope typical_state(uint64_t seq);

// Adds `codec` under `bench` (which owns the --json flag).
void add_protocol_bench_commands(CLI::App& bench);

}  // namespace roadlux::protocol
