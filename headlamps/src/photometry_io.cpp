#include "roadlux/support/read_file.hpp"
#include "roadlux/headlamps/photometry_io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

namespace roadlux::headlamps {
namespace {

struct Failure {
  std::string message;
};

// Latin-1 bytes become UTF-8; valid UTF-8 is kept (IES files are often Latin-1).
std::string to_utf8(std::string_view s) {
  auto valid_utf8 = [](std::string_view t) {
    for (size_t i = 0; i < t.size();) {
      const unsigned char c = static_cast<unsigned char>(t[i]);
      const int n = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
      if (n == 0 || i + n > t.size()) return false;
      for (int k = 1; k < n; ++k)
        if ((static_cast<unsigned char>(t[i + k]) >> 6) != 2) return false;
      i += n;
    }
    return true;
  };
  if (valid_utf8(s)) return std::string(s);
  std::string out;
  for (unsigned char c : s) {
    if (c < 0x80) out += static_cast<char>(c);
    else {
      out += static_cast<char>(0xC0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3F));
    }
  }
  return out;
}

std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    if (end == text.size()) break;
    start = end + 1;
  }
  if (!lines.empty() && lines.back().empty()) lines.pop_back();
  return lines;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::optional<double> to_number(std::string_view tok, bool decimal_comma) {
  double v = 0;
  if (!decimal_comma && !tok.empty() && tok.front() != '+') {  // the common case, without a copy
    const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || !std::isfinite(v)) return std::nullopt;
    return v;
  }
  std::string buf(tok);
  if (decimal_comma) std::replace(buf.begin(), buf.end(), ',', '.');
  if (!buf.empty() && buf.front() == '+') buf.erase(0, 1);
  const auto r = std::from_chars(buf.data(), buf.data() + buf.size(), v);
  if (r.ec != std::errc() || r.ptr != buf.data() + buf.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// Numbers as a token stream across lines, each with its line number (1-based).
class Tokens {
 public:
  Tokens(const std::vector<std::string_view>& lines, size_t first_line, std::string source)
      : source_(std::move(source)), last_line_(lines.size()) {
    for (size_t l = first_line; l < lines.size(); ++l) {
      std::string_view s = lines[l];
      size_t i = 0;
      while (i < s.size()) {
        while (i < s.size() && (std::isspace(static_cast<unsigned char>(s[i])) || s[i] == ',')) ++i;
        size_t j = i;
        while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j])) && s[j] != ',') ++j;
        if (j > i) toks_.push_back({s.substr(i, j - i), l + 1});
        i = j;
      }
    }
  }
  bool done() const { return pos_ >= toks_.size(); }
  size_t line() const { return pos_ < toks_.size() ? toks_[pos_].line : last_line_; }
  size_t left() const { return toks_.size() - pos_; }

  [[noreturn]] void fail(size_t line, const std::string& what) const {
    throw Failure{fmt::format("{}:{}: {}", source_, line, what)};
  }

  // The next number; `what` describes it for the error ("the number of lamps").
  double number(const std::string& what) {
    if (done()) fail(last_line_, fmt::format("the file ends where {} was expected", what));
    const auto& t = toks_[pos_];
    auto v = to_number(t.text, false);
    if (!v) fail(t.line, fmt::format("expected {} (a number), found \"{}\"", what, t.text));
    ++pos_;
    return *v;
  }
  int integer(const std::string& what, int lo, int hi) {
    const size_t l = line();
    const double v = number(what);
    if (v != std::floor(v) || v < lo || v > hi) fail(l, fmt::format("expected {} (an integer {}..{}), found {}", what, lo, hi, v));
    return static_cast<int>(v);
  }
  // n numbers of a block; if the stream ends early, says how many were found.
  std::vector<double> block(size_t n, const std::string& what, const std::string& unit_name) {
    std::vector<double> out;
    out.reserve(n);
    for (size_t k = 0; k < n; ++k) {
      if (done())
        fail(last_line_, fmt::format("expected {} {}, found {} (the file ends)", n, what, out.size()));
      const auto& t = toks_[pos_];
      auto v = to_number(t.text, false);
      if (!v) fail(t.line, fmt::format("expected {} {} as numbers, found \"{}\" as {} {}", n, what, t.text, ordinal(k + 1), unit_name));
      out.push_back(*v);
      ++pos_;
    }
    return out;
  }
  size_t token_line(size_t back) const { return toks_[pos_ - back].line; }
  std::string_view peek() const { return toks_[pos_].text; }

  static std::string ordinal(size_t k) {
    const char* suf = (k % 100 >= 11 && k % 100 <= 13) ? "th" : k % 10 == 1 ? "st" : k % 10 == 2 ? "nd" : k % 10 == 3 ? "rd" : "th";
    return fmt::format("{}{}", k, suf);
  }

 private:
  struct Tok {
    std::string_view text;
    size_t line;
  };
  std::string source_;
  std::vector<Tok> toks_;
  size_t pos_ = 0;
  size_t last_line_;
};

// Angles must increase strictly; a drop means the block was shorter than announced.
void check_increasing(const Tokens& t, const std::vector<double>& a, size_t first_token_back, const std::string& what) {
  for (size_t i = 1; i < a.size(); ++i) {
    if (!(a[i] > a[i - 1])) {
      const size_t line = t.token_line(first_token_back - i);
      t.fail(line, fmt::format("{} must increase; {} follows {} (is the count of {} wrong? {} found before this one)",
                               what, a[i], a[i - 1], what, i));
    }
  }
}

void set_symmetry(Photometry& p, const Tokens* t, size_t line) {
  const double h0 = p.horizontal_deg.front(), h1 = p.horizontal_deg.back();
  const double v0 = p.vertical_deg.front(), v1 = p.vertical_deg.back();
  auto bad = [&](const std::string& what) {
    if (t) t->fail(line, what);
    throw Failure{what};
  };
  if (p.type == PhotometricType::kC) {
    if (v0 < 0 || v1 > 180) bad(fmt::format("Type C vertical angles must lie in 0..180, found {}..{}", v0, v1));
    if (h0 < 0 || h1 > 360) bad(fmt::format("Type C horizontal angles must lie in 0..360, found {}..{}", h0, h1));
    if (p.nh() == 1) p.symmetry = HorizontalSymmetry::kRotational;
    else if (h0 == 0 && h1 == 90) p.symmetry = HorizontalSymmetry::kQuadrant;
    else if (h0 == 0 && h1 == 180) p.symmetry = HorizontalSymmetry::kBilateral;
    else if (h0 == 90 && h1 == 270) p.symmetry = HorizontalSymmetry::kBilateral90;
    else if (h0 == 0) p.symmetry = HorizontalSymmetry::kNone;
    else bad(fmt::format("Type C horizontal angles must start at 0 (or run 90..270), found {}..{}", h0, h1));
  } else {
    const double hmax = p.type == PhotometricType::kA ? 90 : 180;
    const double vmax = p.type == PhotometricType::kA ? 180 : 90;
    if (h0 < -hmax || h1 > hmax) bad(fmt::format("Type {} horizontal angles must lie in -{}..{}, found {}..{}",
                                                 p.type == PhotometricType::kA ? 'A' : 'B', hmax, hmax, h0, h1));
    if (v0 < -vmax || v1 > vmax) bad(fmt::format("Type {} vertical angles must lie in -{}..{}, found {}..{}",
                                                 p.type == PhotometricType::kA ? 'A' : 'B', vmax, vmax, v0, v1));
    if (p.nh() == 1) p.symmetry = HorizontalSymmetry::kRotational;
    else if (h0 == 0) p.symmetry = HorizontalSymmetry::kBilateral;  // 0..90: laterally symmetric
    else p.symmetry = HorizontalSymmetry::kNone;
    p.vertical_mirror = (v0 == 0 && p.nv() > 1);  // 0..90: symmetric about the horizontal plane
  }
}

struct Tilt {
  std::vector<double> angles, factors;
  double factor_at_zero() const {
    if (angles.empty()) return 1.0;
    if (0.0 <= angles.front()) return factors.front();
    for (size_t i = 0; i + 1 < angles.size(); ++i)
      if (angles[i] <= 0.0 && 0.0 <= angles[i + 1])
        return factors[i] + (factors[i + 1] - factors[i]) * (0.0 - angles[i]) / (angles[i + 1] - angles[i]);
    return factors.back();
  }
};

Tilt read_tilt_block(Tokens& t) {
  Tilt tilt;
  t.integer("the lamp-to-luminaire geometry (1, 2 or 3)", 1, 3);
  const int n = t.integer("the number of tilt angles", 1, 10000);
  tilt.angles = t.block(static_cast<size_t>(n), "tilt angles", "angle");
  tilt.factors = t.block(static_cast<size_t>(n), "tilt multiplying factors", "factor");
  for (size_t i = 0; i < tilt.factors.size(); ++i)
    if (tilt.factors[i] < 0) t.fail(t.token_line(tilt.factors.size() - i), "tilt multiplying factors must not be negative");
  return tilt;
}

}  // namespace

Result<Photometry> parse_ies(std::string_view text, const std::string& source,
                                    const std::string& base_dir) {
  try {
    const auto lines = split_lines(text);
    if (lines.empty()) throw Failure{source + ":1: empty file (expected an IES LM-63 header)"};
    Photometry p;
    p.format = FileFormat::kIes;
    p.source = source;
    size_t l = 0;
    const std::string first(trim(lines[0]));
    if (first.rfind("IESNA:LM-63-", 0) == 0) p.format_version = first.substr(6), l = 1;
    else if (first.rfind("IES:LM-63-", 0) == 0) p.format_version = first.substr(4), l = 1;
    else if (first.rfind("IESNA91", 0) == 0) p.format_version = "LM-63-1991", l = 1;
    else p.format_version = "LM-63-1986";
    size_t tilt_line = lines.size();
    for (; l < lines.size(); ++l) {
      const std::string_view s = trim(lines[l]);
      if (s.rfind("TILT=", 0) == 0 || s.rfind("TILT =", 0) == 0) {
        tilt_line = l;
        break;
      }
      if (!s.empty() && s.front() == '[') {
        const size_t close = s.find(']');
        if (close == std::string_view::npos)
          throw Failure{fmt::format("{}:{}: keyword line without a closing ']'", source, l + 1)};
        p.keywords.push_back({std::string(s.substr(1, close - 1)), to_utf8(trim(s.substr(close + 1)))});
      } else if (!s.empty()) {
        p.keywords.push_back({"", to_utf8(s)});  // 1986 files: free label lines
      }
    }
    if (tilt_line == lines.size())
      throw Failure{fmt::format("{}:{}: no TILT= line (expected TILT=NONE, TILT=INCLUDE or TILT=<file> before the "
                                "photometric data)", source, lines.size())};
    const std::string_view tl = trim(lines[tilt_line]);
    const std::string tilt_value(trim(tl.substr(tl.find('=') + 1)));
    p.tilt = tilt_value;
    Tokens t(lines, tilt_line + 1, source);
    Tilt tilt;
    if (tilt_value == "INCLUDE") {
      tilt = read_tilt_block(t);
    } else if (tilt_value.empty()) {
      throw Failure{fmt::format("{}:{}: TILT= needs NONE, INCLUDE or the name of a tilt file", source, tilt_line + 1)};
    } else if (tilt_value != "NONE") {
      // A TILT file lies beside the IES file: a bare file name, no folder, no "..", no absolute
      // path (an IES file must not make the reader open, and quote, any file of the machine).
      const std::filesystem::path name(tilt_value);
      if (name.is_absolute() || name.has_parent_path() || tilt_value == "." || tilt_value == ".." ||
          tilt_value.find_first_of("/\\") != std::string::npos)
        throw Failure{fmt::format("{}:{}: TILT file \"{}\": only a file beside the IES file is read (a bare name)", source,
                                  tilt_line + 1, tilt_value)};
      const auto path = std::filesystem::path(base_dir) / name;
      std::error_code ec;
      std::ifstream f;
      // A regular file of at most 1 MiB (a tilt table is a few hundred numbers): no FIFO, no device.
      if (std::filesystem::is_regular_file(path, ec) && std::filesystem::file_size(path, ec) <= (1u << 20) && !ec)
        f.open(path, std::ios::binary);
      if (!f)
        throw Failure{fmt::format("{}:{}: TILT file {} cannot be opened (a regular file of at most 1 MiB beside the IES file)",
                                  source, tilt_line + 1, path.string())};
      std::ostringstream ss;
      ss << f.rdbuf();
      const std::string tilt_text = ss.str();
      const auto tilt_lines = split_lines(tilt_text);
      Tokens tt(tilt_lines, 0, path.string());
      try {
        tilt = read_tilt_block(tt);
      } catch (const Failure& inner) {
        throw Failure{fmt::format("{}:{}: in the TILT file: {}", source, tilt_line + 1, inner.message)};
      }
    }

    p.num_lamps = t.integer("the number of lamps", 1, 1000);
    p.lumens_per_lamp = t.number("the lumens per lamp (-1 for absolute photometry)");
    if (p.lumens_per_lamp <= 0 && p.lumens_per_lamp != -1)
      t.fail(t.token_line(1), fmt::format("lumens per lamp must be positive or -1, found {}", p.lumens_per_lamp));
    p.multiplier = t.number("the candela multiplier");
    if (p.multiplier <= 0) t.fail(t.token_line(1), fmt::format("the candela multiplier must be positive, found {}", p.multiplier));
    const int nv = t.integer("the number of vertical angles", 1, 100000);
    const int nh = t.integer("the number of horizontal angles", 1, 100000);
    if (static_cast<long long>(nv) * nh > 50'000'000)
      t.fail(t.token_line(1), fmt::format("{} x {} candela values is more than this reader takes (50 million)", nv, nh));
    const int type = t.integer("the photometric type (1 = C, 2 = B, 3 = A)", 1, 3);
    p.type = static_cast<PhotometricType>(type);
    t.integer("the units type (1 = feet, 2 = metres)", 1, 2);
    t.number("the luminous opening width");
    t.number("the luminous opening length");
    t.number("the luminous opening height");
    const double ballast = t.number("the ballast factor");
    const double factor2 = t.number("the ballast-lamp photometric factor / file generation type");
    p.input_watts = t.number("the input watts");
    if (ballast <= 0) t.fail(t.token_line(3), fmt::format("the ballast factor must be positive, found {}", ballast));
    // LM-63-1995 and older: a ballast-lamp photometric factor multiplies the candela; 2002 calls
    // the field future use (1), 2019 a file generation type: neither scales.
    const bool old = p.format_version == "LM-63-1986" || p.format_version == "LM-63-1991" || p.format_version == "LM-63-1995";
    const double blp = old && factor2 > 0 ? factor2 : 1.0;

    p.vertical_deg = t.block(static_cast<size_t>(nv), "vertical angles", "vertical angle");
    check_increasing(t, p.vertical_deg, static_cast<size_t>(nv), "vertical angles");
    p.horizontal_deg = t.block(static_cast<size_t>(nh), "horizontal angles", "horizontal angle");
    check_increasing(t, p.horizontal_deg, static_cast<size_t>(nh), "horizontal angles");
    set_symmetry(p, &t, t.token_line(static_cast<size_t>(nh)));
    const size_t n = static_cast<size_t>(nv) * nh;
    std::vector<double> cd = t.block(n, fmt::format("candela values ({} horizontal x {} vertical)", nh, nv), "value");
    for (size_t i = 0; i < n; ++i)
      if (cd[i] < 0)
        t.fail(t.token_line(n - i), fmt::format("candela values must not be negative, found {} (horizontal angle {}, "
                                                "vertical angle {})", cd[i], p.horizontal_deg[i / nv], p.vertical_deg[i % nv]));
    if (!t.done())
      t.fail(t.line(), fmt::format("unexpected \"{}\" after the {} candela values (is a count in the header too small?)",
                                   t.peek(), n));
    const double scale = p.multiplier * ballast * blp * tilt.factor_at_zero();
    for (double& c : cd) c *= scale;
    p.candela = std::move(cd);
    return p;
  } catch (const Failure& f) {
    return make_error(f.message);
  }
}

Result<Photometry> parse_eulumdat(std::string_view text, const std::string& source) {
  try {
    const auto lines = split_lines(text);
    size_t l = 0;
    auto need = [&](const std::string& what) -> std::string_view {
      if (l >= lines.size())
        throw Failure{fmt::format("{}:{}: the file ends where {} was expected", source, lines.size(), what)};
      return lines[l++];
    };
    auto num = [&](const std::string& what) {
      const std::string_view s = trim(need(what));
      auto v = to_number(s, true);
      if (!v) throw Failure{fmt::format("{}:{}: expected {} (a number), found \"{}\"", source, l, what, s)};
      return *v;
    };
    auto integer = [&](const std::string& what, int lo, int hi) {
      const double v = num(what);
      if (v != std::floor(v) || v < lo || v > hi)
        throw Failure{fmt::format("{}:{}: expected {} (an integer {}..{}), found {}", source, l, what, lo, hi, v)};
      return static_cast<int>(v);
    };
    Photometry p;
    p.format = FileFormat::kEulumdat;
    p.format_version = "EULUMDAT";
    p.source = source;
    p.type = PhotometricType::kC;
    p.keywords.push_back({"company", to_utf8(trim(need("the company identification")))});
    integer("the type indicator Ityp (0..3)", 0, 3);
    const int isym = integer("the symmetry indicator Isym (0..4)", 0, 4);
    const int mc = integer("the number of C planes Mc", 1, 3600);
    num("the distance between C planes Dc");
    const int ng = integer("the number of intensities per C plane Ng", 1, 18001);
    num("the distance between intensities Dg");
    p.keywords.push_back({"report", to_utf8(trim(need("the measurement report number")))});
    p.keywords.push_back({"luminaire", to_utf8(trim(need("the luminaire name")))});
    p.keywords.push_back({"number", to_utf8(trim(need("the luminaire number")))});
    p.keywords.push_back({"file", to_utf8(trim(need("the file name")))});
    p.keywords.push_back({"date", to_utf8(trim(need("the date/user")))});
    for (const char* what : {"the luminaire length/diameter (mm)", "the luminaire width (mm)", "the luminaire height (mm)",
                             "the luminous area length/diameter (mm)", "the luminous area width (mm)",
                             "the luminous area height at C0 (mm)", "the luminous area height at C90 (mm)",
                             "the luminous area height at C180 (mm)", "the luminous area height at C270 (mm)",
                             "the downward flux fraction (%)", "the light output ratio (%)"})
      num(what);
    const double conversion = num("the conversion factor for luminous intensities");
    num("the tilt during measurement");
    const int nsets = integer("the number of standard lamp sets", 1, 20);
    double flux = 0;
    int lamps = 0;
    for (int s = 0; s < nsets; ++s) {
      const int count = integer(fmt::format("the number of lamps of set {}", s + 1), -1000, 1000);
      need(fmt::format("the lamp type of set {}", s + 1));
      const double f = num(fmt::format("the total luminous flux of set {} (lm)", s + 1));
      need(fmt::format("the colour temperature of set {}", s + 1));
      need(fmt::format("the colour rendering of set {}", s + 1));
      num(fmt::format("the wattage of set {}", s + 1));
      if (s == 0) flux = f, lamps = std::abs(count);  // intensities refer to the first set
    }
    if (flux <= 0) throw Failure{fmt::format("{}: the luminous flux of lamp set 1 must be positive, found {}", source, flux)};
    for (int k = 0; k < 10; ++k) num(fmt::format("the direct ratio for room index {}", k + 1));
    std::vector<double> c(static_cast<size_t>(mc)), g(static_cast<size_t>(ng));
    const size_t c_line = l + 1;
    for (auto& x : c) x = num("a C-plane angle");
    const size_t g_line = l + 1;
    for (auto& x : g) x = num("a gamma angle");
    for (size_t i = 1; i < c.size(); ++i)
      if (!(c[i] > c[i - 1])) throw Failure{fmt::format("{}:{}: C angles must increase; {} follows {}", source, c_line + i, c[i], c[i - 1])};
    for (size_t i = 1; i < g.size(); ++i)
      if (!(g[i] > g[i - 1])) throw Failure{fmt::format("{}:{}: gamma angles must increase; {} follows {}", source, g_line + i, g[i], g[i - 1])};
    // Which C planes are stored for each symmetry.
    std::vector<double> planes;
    switch (isym) {
      case 0: planes = c; break;
      case 1: planes = {0.0}; break;
      case 2: for (double x : c) if (x <= 180.0 + 1e-9) planes.push_back(x); break;
      case 3: for (double x : c) if (x >= 90.0 - 1e-9 && x <= 270.0 + 1e-9) planes.push_back(x); break;
      case 4: for (double x : c) if (x <= 90.0 + 1e-9) planes.push_back(x); break;
    }
    const size_t expected_planes = isym == 0 ? mc : isym == 1 ? 1 : isym == 4 ? mc / 4 + 1 : mc / 2 + 1;
    if (planes.size() != expected_planes)
      throw Failure{fmt::format("{}:{}: Isym {} with Mc = {} needs {} C planes in its range, the C angles give {}", source,
                                c_line, isym, mc, expected_planes, planes.size())};
    const size_t n = planes.size() * g.size();
    std::vector<double> cd;
    cd.reserve(n);
    for (size_t k = 0; k < n; ++k) {
      if (l >= lines.size())
        throw Failure{fmt::format("{}:{}: expected {} luminous intensities ({} planes x {}), found {} (the file ends)", source,
                                  lines.size(), n, planes.size(), g.size(), k)};
      const double v = num("a luminous intensity (cd/klm)");
      if (v < 0) throw Failure{fmt::format("{}:{}: luminous intensities must not be negative, found {}", source, l, v)};
      cd.push_back(v * conversion * flux / 1000.0);
    }
    for (; l < lines.size(); ++l)
      if (!trim(lines[l]).empty())
        throw Failure{fmt::format("{}:{}: unexpected \"{}\" after the {} luminous intensities", source, l + 1, trim(lines[l]), n)};
    p.vertical_deg = g;
    p.horizontal_deg = planes;
    p.candela = std::move(cd);
    p.num_lamps = std::max(lamps, 1);
    p.lumens_per_lamp = flux / p.num_lamps;
    set_symmetry(p, nullptr, 0);
    // Isym decides, not the angles: a one-plane Isym 1 file is rotational whatever its C angle.
    if (isym == 1) p.symmetry = HorizontalSymmetry::kRotational;
    return p;
  } catch (const Failure& f) {
    return make_error(f.message.rfind(source, 0) == 0 ? f.message : source + ": " + f.message);
  }
}

Result<Photometry> load_photometry(const std::string& path) {
  auto read = support::read_regular_file(path, kMaxPhotometryFileBytes, "photometry file");
  if (!read) return read.error();
  const std::string& text = *read;
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  const std::string dir = std::filesystem::path(path).parent_path().string();
  if (ext == ".ldt") return parse_eulumdat(text, path);
  if (ext == ".ies" || text.find("TILT=") != std::string::npos) return parse_ies(text, path, dir.empty() ? "." : dir);
  return parse_eulumdat(text, path);
}

namespace {
// Shortest text that reads back to the same double.
std::string exact(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
void write_wrapped(std::string& out, const std::vector<double>& values, size_t begin, size_t end) {
  int col = 0;
  for (size_t i = begin; i < end; ++i) {
    out += exact(values[i]);
    out += (++col % 10 == 0 || i + 1 == end) ? '\n' : ' ';
  }
}
}  // namespace

std::string write_ies(const Photometry& p) {
  std::string out = "IESNA:LM-63-2002\n";
  bool has_test = false;
  for (const auto& [k, v] : p.keywords) {
    if (k.empty()) continue;
    has_test |= k == "TEST";
    out += fmt::format("[{}] {}\n", k, v);
  }
  if (!has_test) out = "IESNA:LM-63-2002\n[TEST] roadlux\n" + out.substr(std::string("IESNA:LM-63-2002\n").size());
  out += "TILT=NONE\n";
  // Candela are written absolute (multiplier 1); lumens are kept when the photometry has them.
  out += fmt::format("{} {} 1 {} {} {} 2 0 0 0\n", p.num_lamps, exact(p.lumens_per_lamp), p.nv(), p.nh(),
                     static_cast<int>(p.type));
  out += fmt::format("1 1 {}\n", exact(p.input_watts));
  write_wrapped(out, p.vertical_deg, 0, p.nv());
  write_wrapped(out, p.horizontal_deg, 0, p.nh());
  for (size_t h = 0; h < p.nh(); ++h) write_wrapped(out, p.candela, h * p.nv(), (h + 1) * p.nv());
  return out;
}

std::string write_eulumdat(const Photometry& p, double lamp_flux_lm) {
  if (p.type != PhotometricType::kC) throw std::invalid_argument("EULUMDAT holds Type C photometry only");
  int isym = 0;
  switch (p.symmetry) {
    case HorizontalSymmetry::kNone: isym = 0; break;
    case HorizontalSymmetry::kRotational: isym = 1; break;
    case HorizontalSymmetry::kBilateral: isym = 2; break;
    case HorizontalSymmetry::kBilateral90: isym = 3; break;
    case HorizontalSymmetry::kQuadrant: isym = 4; break;
  }
  // Mc planes over 0..360 at the stored spacing (assumed uniform).
  const double dc = p.nh() > 1 ? p.horizontal_deg[1] - p.horizontal_deg[0] : 15.0;
  const int mc = static_cast<int>(std::lround(360.0 / dc));
  const double dg = p.nv() > 1 ? p.vertical_deg[1] - p.vertical_deg[0] : 0.0;
  std::string o;
  auto line = [&](const std::string& s) { o += s + "\r\n"; };
  line("roadlux");
  line("1");
  line(std::to_string(isym));
  line(std::to_string(mc));
  line(exact(dc));
  line(std::to_string(p.nv()));
  line(exact(dg));
  line("roadlux-generated");
  line("roadlux lamp");
  line("0");
  line("lamp.ldt");
  line("2026-12-12");
  for (int k = 0; k < 9; ++k) line("0");
  line("100");
  line("100");
  line("1");
  line("0");
  line("1");
  line("1");
  line("LED");
  line(exact(lamp_flux_lm));
  line("5000");
  line("80");
  line("10");
  for (int k = 0; k < 10; ++k) line("0");
  for (int k = 0; k < mc; ++k) line(exact(k * dc));
  for (double g : p.vertical_deg) line(exact(g));
  for (double c : p.candela) line(exact(c * 1000.0 / lamp_flux_lm));
  return o;
}

}  // namespace roadlux::headlamps
