#pragma once
// `roadlux lamp assess --rendered`: the road illuminance of a lamp set drawn by the server's own
// renderer, to check it against the CPU photometry of headlamps/. A flat road of a white
// Lambertian material (rho = 1) with no sun and no sky, seen from straight above through a
// parallel projection whose pixel centres are the isolux grid's nodes: E = pi L / rho.

#include <string>

#include "roadlux/headlamps/assessment.hpp"
#include "roadlux/support/error.hpp"

namespace roadlux::visual_server {

// Needs no GL context current: creates a headless one for the call.
Result<headlamps::IsoluxGrid> render_isolux(const headlamps::LampSet& set, headlamps::BeamRole role,
                                            const headlamps::IsoluxGrid& like, const std::string& exr_path);

}  // namespace roadlux::visual_server
