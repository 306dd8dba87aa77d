#pragma once
// Readers for IES LM-63 (1986, 1991, 1995, 2002, 2019) and EULUMDAT (.ldt), writers for both.
// A reader either returns a whole lamp or an error naming the file, the line and what was
// expected; never a partial lamp.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "roadlux/headlamps/photometry.hpp"
#include "roadlux/support/error.hpp"

namespace roadlux::headlamps {

// `source` names the file in messages ("lamp.ies:14: expected 37 vertical angles, found 36");
// TILT=<file> is resolved relative to `base_dir`.
Result<Photometry> parse_ies(std::string_view text, const std::string& source, const std::string& base_dir = ".");
Result<Photometry> parse_eulumdat(std::string_view text, const std::string& source);
// By extension (.ies, .ldt; any case), else by content.
// Only a regular file of at most kMaxPhotometryFileBytes (the upload limit too) is read.
inline constexpr uint64_t kMaxPhotometryFileBytes = 16u << 20;
Result<Photometry> load_photometry(const std::string& path);

// IES LM-63-2002, the photometry's own type and grid, absolute candela (lumens -1 unless the
// photometry carries lumens), every number written so that it reads back bit-exactly.
std::string write_ies(const Photometry& p);
// EULUMDAT of a Type C photometry (Isym from its symmetry), cd/klm for `lamp_flux_lm`.
std::string write_eulumdat(const Photometry& p, double lamp_flux_lm);

}  // namespace roadlux::headlamps
