#include "volume/plus_config.h"

#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>

#include <tinyxml2.h>

#include "core/errors.h"
#include "core/whole_file.h"
#include "volume/tracked_frames.h"

namespace robus::volume {

namespace {

// Line of an element, for messages.
std::string at(const tinyxml2::XMLElement& e) { return "line " + std::to_string(e.GetLineNum()) + ": "; }

const char* attribute(const tinyxml2::XMLElement& e, const char* key) { return e.Attribute(key); }

// First descendant element of that name, depth first (tinyxml2 bounds the depth of a document).
const tinyxml2::XMLElement* find_descendant(const tinyxml2::XMLElement& e, const char* name) {
  for (const auto* c = e.FirstChildElement(); c; c = c->NextSiblingElement()) {
    if (std::strcmp(c->Name(), name) == 0) return c;
    if (const auto* d = find_descendant(*c, name)) return d;
  }
  return nullptr;
}

std::vector<double> numbers(const std::string& path, const tinyxml2::XMLElement& e, const std::string& key,
                            const std::string& v, std::size_t expected) {
  std::istringstream is(v);
  std::vector<double> out;
  std::string tok;
  while (is >> tok) {
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(x))
      throw InputError(path, at(e) + "<" + e.Name() + "> " + key + ": '" + tok + "' is not a number");
    out.push_back(x);
  }
  if (expected && out.size() != expected)
    throw InputError(path, at(e) + "<" + e.Name() + "> " + key + ": expected " + std::to_string(expected) +
                               " numbers, found " + std::to_string(out.size()));
  return out;
}

// A count or pixel/voxel index given as a number: it must be a whole number that an int holds
// (a cast of anything else is undefined).
int whole(const std::string& path, const tinyxml2::XMLElement& e, const std::string& key, double x) {
  if (x != std::floor(x) || std::abs(x) > 1.0e9)
    throw InputError(path, at(e) + "<" + e.Name() + "> " + key + ": " + std::to_string(x) + " is not a whole number");
  return static_cast<int>(x);
}

}  // namespace

PlusConfig read_plus_config(const std::string& path) { return parse_plus_config(read_whole_file(path), path); }

PlusConfig parse_plus_config(const std::string& text, const std::string& path) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(text.data(), text.size()) != tinyxml2::XML_SUCCESS)
    throw InputError(path, "line " + std::to_string(doc.ErrorLineNum()) + ": malformed XML: " + doc.ErrorName() +
                               (doc.ErrorStr() ? std::string(" (") + doc.ErrorStr() + ")" : std::string()));
  const tinyxml2::XMLElement* root = doc.RootElement();
  if (!root) throw InputError(path, "malformed XML: no root element");
  if (std::strcmp(root->Name(), "PlusConfiguration") != 0)
    throw InputError(path, std::string("root element is <") + root->Name() + ">, expected <PlusConfiguration>");
  PlusConfig cfg;
  if (const auto* cd = root->FirstChildElement("CoordinateDefinitions")) {
    for (const auto* t = cd->FirstChildElement("Transform"); t; t = t->NextSiblingElement("Transform")) {
      const char* from_attr = attribute(*t, "From");
      const char* to_attr = attribute(*t, "To");
      const char* mat = attribute(*t, "Matrix");
      if (!from_attr || !to_attr || !mat) throw InputError(path, at(*t) + "<Transform> needs From, To and Matrix");
      const std::string from = from_attr, to = to_attr;
      const auto v = numbers(path, *t, "Matrix", mat, 16);
      Eigen::Matrix4d m;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<std::size_t>(r * 4 + c)];
      if (const auto p = transform_problem(m); !p.empty())
        throw InputError(path, at(*t) + "transform " + from + "To" + to + ": " + p);
      cfg.transforms[from + "To" + to] = m;
    }
  }
  if (const auto* vr = find_descendant(*root, "VolumeReconstruction")) {
    PlusVolumeReconstruction r;
    auto vec = [&](const char* key, std::size_t n) -> std::optional<std::vector<double>> {
      if (const char* a = attribute(*vr, key)) return numbers(path, *vr, key, a, n);
      return std::nullopt;
    };
    auto word = [&](const char* key) -> std::optional<std::string> {
      if (const char* a = attribute(*vr, key)) return std::string(a);
      return std::nullopt;
    };
    auto bad = [&](const std::string& key, const std::string& v, const std::string& allowed) {
      throw InputError(path, at(*vr) + "<VolumeReconstruction> " + key + "=\"" + v +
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
      for (int k = 0; k < 6; ++k)
        e[static_cast<std::size_t>(k)] = whole(path, *vr, "OutputExtent", (*v)[static_cast<std::size_t>(k)]);
      r.output_extent = e;
    }
    if (auto v = vec("ClipRectangleOrigin", 2))
      r.clip_origin = std::array<int, 2>{whole(path, *vr, "ClipRectangleOrigin", (*v)[0]),
                                         whole(path, *vr, "ClipRectangleOrigin", (*v)[1])};
    if (auto v = vec("ClipRectangleSize", 2))
      r.clip_size = std::array<int, 2>{whole(path, *vr, "ClipRectangleSize", (*v)[0]),
                                       whole(path, *vr, "ClipRectangleSize", (*v)[1])};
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
        throw InputError(path, at(*vr) + "CompoundingMode IMPORTANCE_MASK is not supported by robus");
      if (*v != "MEAN" && *v != "MAXIMUM" && *v != "LATEST") bad("CompoundingMode", *v, "MEAN, MAXIMUM, LATEST");
      r.compounding = *v;
    } else if (auto c = word("Calculation"); c && *c == "MAXIMUM") {
      r.compounding = "MAXIMUM";
    } else if (auto c2 = word("Compounding"); c2 && *c2 == "OFF") {
      r.compounding = "LATEST";
    }
    r.line = vr->GetLineNum();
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
    if (auto v = vec("NumberOfThreads", 1)) r.number_of_threads = whole(path, *vr, "NumberOfThreads", (*v)[0]);
    if (auto v = vec("PixelRejectionThreshold", 1)) r.pixel_rejection_threshold = (*v)[0];
    if (auto v = vec("SkipInterval", 1)) r.skip_interval = std::max(1, whole(path, *vr, "SkipInterval", (*v)[0]));
    if (const auto* hf = vr->FirstChildElement("HoleFilling")) {
      for (const auto* k = hf->FirstChildElement("HoleFillingElement"); k; k = k->NextSiblingElement("HoleFillingElement")) {
        PlusHoleFillingKernel kernel;
        const char* type = attribute(*k, "Type");
        if (!type) throw InputError(path, at(*k) + "<HoleFillingElement> needs Type");
        kernel.type = type;
        for (auto& ch : kernel.type) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        kernel.line = k->GetLineNum();
        if (kernel.type != "STICK" && kernel.type != "GAUSSIAN" && kernel.type != "GAUSSIAN_ACCUMULATION" &&
            kernel.type != "NEAREST_NEIGHBOR" && kernel.type != "DISTANCE_WEIGHT_INVERSE")
          throw InputError(path, at(*k) + "<HoleFillingElement> Type=\"" + std::string(type) +
                                     "\" is not one of STICK, GAUSSIAN, GAUSSIAN_ACCUMULATION, NEAREST_NEIGHBOR, DISTANCE_WEIGHT_INVERSE");
        auto num = [&](const char* key, double* out) {
          if (const char* a = attribute(*k, key)) *out = numbers(path, *k, key, a, 1)[0];
        };
        double size = kernel.size, sticks = kernel.number_of_sticks_to_use, len = kernel.stick_length_limit;
        num("Size", &size);
        num("Stdev", &kernel.stdev);
        num("MinimumKnownVoxelsRatio", &kernel.minimum_known_ratio);
        num("StickLengthLimit", &len);
        num("NumberOfSticksToUse", &sticks);
        kernel.size = whole(path, *k, "Size", size);
        kernel.stick_length_limit = whole(path, *k, "StickLengthLimit", len);
        kernel.number_of_sticks_to_use = whole(path, *k, "NumberOfSticksToUse", sticks);
        r.hole_filling.push_back(kernel);
      }
    }
    cfg.reconstruction = r;
  }
  return cfg;
}

}  // namespace robus::volume
