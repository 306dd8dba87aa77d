#pragma once
// `roadlux session run`: in its own library (it renders, so it depends on the visual server).

namespace CLI {
class App;
}

namespace roadlux::scenarios {

void add_session_command(CLI::App& app);

}  // namespace roadlux::scenarios
