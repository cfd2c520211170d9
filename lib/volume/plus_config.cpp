#include "volume/plus_config.h"

#include <array>
#include <cctype>
#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "core/whole_file.h"
#include "volume/tracked_frames.h"

namespace robus::volume {

const std::string* XmlElement::attribute(const std::string& key) const {
  for (const auto& [k, v] : attributes)
    if (k == key) return &v;
  return nullptr;
}

const XmlElement* XmlElement::child(const std::string& n) const {
  for (const auto& c : children)
    if (c->name == n) return c.get();
  return nullptr;
}

const XmlElement* XmlElement::find(const std::string& n) const {
  for (const auto& c : children) {
    if (c->name == n) return c.get();
    if (const auto* d = c->find(n)) return d;
  }
  return nullptr;
}

namespace {

class XmlParser {
 public:
  XmlParser(const std::string& text, const std::string& path) : s_(text), path_(path) {}

  std::unique_ptr<XmlElement> document() {
    std::unique_ptr<XmlElement> root;
    while (true) {
      skip_misc();
      if (i_ >= s_.size()) break;
      if (s_[i_] != '<') fail("text outside the root element");
      if (root) fail("more than one root element");
      root = element();
    }
    if (!root) fail("no root element");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    int line = 1;
    for (std::size_t k = 0; k < i_ && k < s_.size(); ++k) line += s_[k] == '\n';
    throw InputError(path_, "line " + std::to_string(line) + ": malformed XML: " + what);
  }
  int line() const {
    int line = 1;
    for (std::size_t k = 0; k < i_ && k < s_.size(); ++k) line += s_[k] == '\n';
    return line;
  }
  bool starts(const char* p) const { return s_.compare(i_, std::char_traits<char>::length(p), p) == 0; }
  void skip_ws() { while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_; }
  void skip_until(const char* end) {
    const auto e = s_.find(end, i_);
    if (e == std::string::npos) fail(std::string("unterminated construct (no '") + end + "')");
    i_ = e + std::char_traits<char>::length(end);
  }
  // Whitespace, comments, processing instructions, DOCTYPE.
  void skip_misc() {
    while (true) {
      skip_ws();
      if (starts("<?")) skip_until("?>");
      else if (starts("<!--")) skip_until("-->");
      else if (starts("<!")) skip_until(">");
      else return;
    }
  }
  std::string name() {
    const std::size_t b = i_;
    while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '_' || s_[i_] == '-' ||
                              s_[i_] == '.' || s_[i_] == ':'))
      ++i_;
    if (i_ == b) fail("expected a name");
    return s_.substr(b, i_ - b);
  }
  std::string decode(const std::string& v) {
    std::string out;
    for (std::size_t k = 0; k < v.size(); ++k) {
      if (v[k] != '&') { out += v[k]; continue; }
      const auto semi = v.find(';', k);
      if (semi == std::string::npos) fail("unterminated entity in attribute");
      const std::string e = v.substr(k + 1, semi - k - 1);
      if (e == "amp") out += '&';
      else if (e == "lt") out += '<';
      else if (e == "gt") out += '>';
      else if (e == "quot") out += '"';
      else if (e == "apos") out += '\'';
      else if (!e.empty() && e[0] == '#') out += static_cast<char>(std::strtol(e.c_str() + (e[1] == 'x' ? 2 : 1), nullptr, e[1] == 'x' ? 16 : 10));
      else fail("unknown entity &" + e + ";");
      k = semi;
    }
    return out;
  }
  std::unique_ptr<XmlElement> element() {
    auto el = std::make_unique<XmlElement>();
    el->line = line();
    ++i_;  // '<'
    el->name = name();
    while (true) {
      skip_ws();
      if (i_ >= s_.size()) fail("unterminated start tag <" + el->name + ">");
      if (starts("/>")) { i_ += 2; return el; }
      if (s_[i_] == '>') { ++i_; break; }
      const std::string key = name();
      skip_ws();
      if (i_ >= s_.size() || s_[i_] != '=') fail("attribute " + key + " has no value");
      ++i_;
      skip_ws();
      if (i_ >= s_.size() || (s_[i_] != '"' && s_[i_] != '\'')) fail("attribute " + key + " value is not quoted");
      const char q = s_[i_++];
      const auto e = s_.find(q, i_);
      if (e == std::string::npos) fail("attribute " + key + " value is unterminated");
      el->attributes.emplace_back(key, decode(s_.substr(i_, e - i_)));
      i_ = e + 1;
    }
    // Content: children and text (ignored) until the matching end tag.
    while (true) {
      if (i_ >= s_.size()) fail("element <" + el->name + "> is not closed");
      if (starts("<!--")) { skip_until("-->"); continue; }
      if (starts("<![CDATA[")) { skip_until("]]>"); continue; }
      if (starts("<?")) { skip_until("?>"); continue; }
      if (starts("</")) {
        i_ += 2;
        const std::string end = name();
        if (end != el->name) fail("</" + end + "> closes <" + el->name + ">");
        skip_ws();
        if (i_ >= s_.size() || s_[i_] != '>') fail("malformed end tag </" + end);
        ++i_;
        return el;
      }
      if (s_[i_] == '<') { el->children.push_back(element()); continue; }
      ++i_;
    }
  }

  const std::string& s_;
  const std::string& path_;
  std::size_t i_ = 0;
};

std::vector<double> numbers(const std::string& path, const XmlElement& e, const std::string& key, const std::string& v,
                            std::size_t expected) {
  std::istringstream is(v);
  std::vector<double> out;
  std::string tok;
  while (is >> tok) {
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(x))
      throw InputError(path, "line " + std::to_string(e.line) + ": <" + e.name + "> " + key + ": '" + tok + "' is not a number");
    out.push_back(x);
  }
  if (expected && out.size() != expected)
    throw InputError(path, "line " + std::to_string(e.line) + ": <" + e.name + "> " + key + ": expected " +
                               std::to_string(expected) + " numbers, found " + std::to_string(out.size()));
  return out;
}

}  // namespace

std::unique_ptr<XmlElement> parse_xml(const std::string& text, const std::string& path) {
  return XmlParser(text, path).document();
}

PlusConfig read_plus_config(const std::string& path) {
  const auto root = parse_xml(read_whole_file(path), path);
  if (root->name != "PlusConfiguration")
    throw InputError(path, "root element is <" + root->name + ">, expected <PlusConfiguration>");
  PlusConfig cfg;
  if (const auto* cd = root->child("CoordinateDefinitions")) {
    for (const auto& t : cd->children) {
      if (t->name != "Transform") continue;
      const auto* from = t->attribute("From");
      const auto* to = t->attribute("To");
      const auto* mat = t->attribute("Matrix");
      if (!from || !to || !mat)
        throw InputError(path, "line " + std::to_string(t->line) + ": <Transform> needs From, To and Matrix");
      const auto v = numbers(path, *t, "Matrix", *mat, 16);
      Eigen::Matrix4d m;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<std::size_t>(r * 4 + c)];
      if (const auto p = transform_problem(m); !p.empty())
        throw InputError(path, "line " + std::to_string(t->line) + ": transform " + *from + "To" + *to + ": " + p);
      cfg.transforms[*from + "To" + *to] = m;
    }
  }
  if (const auto* vr = root->find("VolumeReconstruction")) {
    PlusVolumeReconstruction r;
    auto vec = [&](const char* key, std::size_t n) -> std::optional<std::vector<double>> {
      if (const auto* a = vr->attribute(key)) return numbers(path, *vr, key, *a, n);
      return std::nullopt;
    };
    auto word = [&](const char* key) -> std::optional<std::string> {
      if (const auto* a = vr->attribute(key)) return *a;
      return std::nullopt;
    };
    auto bad = [&](const std::string& key, const std::string& v, const std::string& allowed) {
      throw InputError(path, "line " + std::to_string(vr->line) + ": <VolumeReconstruction> " + key + "=\"" + v +
                                 "\" is not one of " + allowed);
    };
    if (auto v = word("ImageCoordinateFrame")) r.image_frame = *v;
    if (auto v = word("ReferenceCoordinateFrame")) r.reference_frame = *v;
    if (auto v = vec("OutputSpacing", 3)) {
      r.output_spacing = Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
      if (!(r.output_spacing->minCoeff() > 0)) bad("OutputSpacing", *word("OutputSpacing"), "positive spacings");
    }
    if (auto v = vec("OutputOrigin", 3)) r.output_origin = Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
    if (auto v = vec("OutputExtent", 6)) {
      std::array<int, 6> e{};
      for (int k = 0; k < 6; ++k) e[static_cast<std::size_t>(k)] = static_cast<int>((*v)[static_cast<std::size_t>(k)]);
      r.output_extent = e;
    }
    if (auto v = vec("ClipRectangleOrigin", 2)) r.clip_origin = std::array<int, 2>{static_cast<int>((*v)[0]), static_cast<int>((*v)[1])};
    if (auto v = vec("ClipRectangleSize", 2)) r.clip_size = std::array<int, 2>{static_cast<int>((*v)[0]), static_cast<int>((*v)[1])};
    if (auto v = vec("FanAnglesDeg", 2)) r.fan_angles_deg = std::array<double, 2>{(*v)[0], (*v)[1]};
    else if (auto w = vec("FanAngles", 2)) r.fan_angles_deg = std::array<double, 2>{(*w)[0], (*w)[1]};
    if (auto v = vec("FanOriginPixel", 2)) r.fan_origin_pixel = std::array<double, 2>{(*v)[0], (*v)[1]};
    else if (auto w = vec("FanOrigin", 2)) r.fan_origin_pixel = std::array<double, 2>{(*w)[0], (*w)[1]};
    if (auto v = vec("FanRadiusStartPixel", 1)) r.fan_radius_start_pixel = (*v)[0];
    if (auto v = vec("FanRadiusStopPixel", 1)) r.fan_radius_stop_pixel = (*v)[0];
    else if (auto w = vec("FanDepth", 1)) r.fan_radius_stop_pixel = (*w)[0];
    if (auto v = word("Interpolation")) {
      if (*v != "LINEAR" && *v != "NEAREST_NEIGHBOR") bad("Interpolation", *v, "LINEAR, NEAREST_NEIGHBOR");
      r.interpolation = *v;
    }
    if (auto v = word("CompoundingMode")) {
      if (*v == "IMPORTANCE_MASK")
        throw InputError(path, "line " + std::to_string(vr->line) + ": CompoundingMode IMPORTANCE_MASK is not supported by robus");
      if (*v != "MEAN" && *v != "MAXIMUM" && *v != "LATEST") bad("CompoundingMode", *v, "MEAN, MAXIMUM, LATEST");
      r.compounding = *v;
    } else if (auto c = word("Calculation"); c && *c == "MAXIMUM") {
      r.compounding = "MAXIMUM";
    } else if (auto c2 = word("Compounding"); c2 && *c2 == "OFF") {
      r.compounding = "LATEST";
    }
    r.line = vr->line;
    if (auto v = word("Optimization")) {
      if (*v != "NONE" && *v != "PARTIAL" && *v != "FULL") bad("Optimization", *v, "NONE, PARTIAL, FULL");
      r.optimization = *v;
      r.optimization_given = true;
    }
    if (auto v = word("EnableFanAnglesAutoDetect")) {
      if (*v != "TRUE" && *v != "FALSE") bad("EnableFanAnglesAutoDetect", *v, "TRUE, FALSE");
      r.fan_angles_auto_detect = *v == "TRUE";
    }
    if (auto v = word("FillHoles")) {
      if (*v != "ON" && *v != "OFF") bad("FillHoles", *v, "ON, OFF");
      r.fill_holes = *v == "ON";
    }
    if (auto v = vec("NumberOfThreads", 1)) r.number_of_threads = static_cast<int>((*v)[0]);
    if (auto v = vec("PixelRejectionThreshold", 1)) r.pixel_rejection_threshold = (*v)[0];
    if (auto v = vec("SkipInterval", 1)) r.skip_interval = std::max(1, static_cast<int>((*v)[0]));
    if (const auto* hf = vr->child("HoleFilling")) {
      for (const auto& k : hf->children) {
        if (k->name != "HoleFillingElement") continue;
        PlusHoleFillingKernel kernel;
        const auto* type = k->attribute("Type");
        if (!type) throw InputError(path, "line " + std::to_string(k->line) + ": <HoleFillingElement> needs Type");
        kernel.type = *type;
        for (auto& ch : kernel.type) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        kernel.line = k->line;
        if (kernel.type != "STICK" && kernel.type != "GAUSSIAN" && kernel.type != "GAUSSIAN_ACCUMULATION" &&
            kernel.type != "NEAREST_NEIGHBOR" && kernel.type != "DISTANCE_WEIGHT_INVERSE")
          throw InputError(path, "line " + std::to_string(k->line) + ": <HoleFillingElement> Type=\"" + *type +
                                     "\" is not one of STICK, GAUSSIAN, GAUSSIAN_ACCUMULATION, NEAREST_NEIGHBOR, DISTANCE_WEIGHT_INVERSE");
        auto num = [&](const char* key, double* out) {
          if (const auto* a = k->attribute(key)) *out = numbers(path, *k, key, *a, 1)[0];
        };
        double size = kernel.size, sticks = kernel.number_of_sticks_to_use, len = kernel.stick_length_limit;
        num("Size", &size);
        num("Stdev", &kernel.stdev);
        num("MinimumKnownVoxelsRatio", &kernel.minimum_known_ratio);
        num("StickLengthLimit", &len);
        num("NumberOfSticksToUse", &sticks);
        kernel.size = static_cast<int>(size);
        kernel.stick_length_limit = static_cast<int>(len);
        kernel.number_of_sticks_to_use = static_cast<int>(sticks);
        r.hole_filling.push_back(kernel);
      }
    }
    cfg.reconstruction = r;
  }
  return cfg;
}

}  // namespace robus::volume
