#include "sim/lesion_list.h"

#include <set>

#include "core/errors.h"
#include "io/json_schema.h"
#include "io/json_util.h"

namespace robus::sim {

bool lesion_tissue(const std::string& kind, Tissue* tissue) {
  if (kind == "echogenic") *tissue = Tissue::kLesionEchogenic;
  else if (kind == "cyst") *tissue = Tissue::kCyst;
  else if (kind == "hypoechoic") *tissue = Tissue::kLesionHypoechoic;
  else return false;
  return true;
}

namespace {

// Whether `p` lies in the organ called `organ` of `host` ("soft_tissue": in none of them).
bool in_organ(const Phantom& host, const std::string& organ, const Eigen::Vector3d& p, bool* known) {
  bool in_any = false;
  *known = organ == "soft_tissue";
  for (const auto& o : host.organs()) {
    const bool in = o.contains(p);
    in_any |= in;
    if (o.name == organ) {
      *known = true;
      if (in) return true;
    }
  }
  return organ == "soft_tissue" && !in_any;
}

}  // namespace

std::vector<Lesion> parse_lesion_list(const nlohmann::json& doc, const std::string& path, const Phantom& host) {
  io::validate_input_json(doc, "lesion-list", path);
  std::vector<Lesion> lesions;
  std::set<std::string> names;
  const auto& list = doc.at("lesions");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const auto& item = list[i];
    const std::string where = "lesions[" + std::to_string(i) + "]";
    Lesion l;
    l.kind = item.at("kind").get<std::string>();
    if (!lesion_tissue(l.kind, &l.tissue)) throw InputError(path, where + ": unknown kind '" + l.kind + "'");
    l.name = item.value("name", l.kind + "_" + std::to_string(i + 1));
    if (!names.insert(l.name).second) throw InputError(path, where + ": the name '" + l.name + "' is used twice");
    l.diameter = item.at("diameter_m").get<double>();
    const auto& c = item.at("center_m");
    l.center = Eigen::Vector3d(c[0].get<double>(), c[1].get<double>(), c[2].get<double>());
    if (!l.center.allFinite() || !host.inside_body(l.center))
      throw InputError(path, where + " (" + l.name + "): centre_m is not inside the phantom's body");
    l.organ = item.value("organ", std::string());
    if (l.organ.empty()) {
      l.organ = "soft_tissue";
      for (const auto& o : host.organs())
        if (o.contains(l.center)) l.organ = o.name;
    } else {
      bool known = false;
      if (!in_organ(host, l.organ, l.center, &known))
        throw InputError(path, where + " (" + l.name + "): " +
                                   (known ? "its centre is not inside the organ '" + l.organ + "'"
                                          : "no organ is called '" + l.organ + "' (the phantom's organs, or soft_tissue)"));
    }
    lesions.push_back(l);
  }
  return lesions;
}

std::vector<Lesion> read_lesion_list(const std::string& path, const Phantom& host) {
  return parse_lesion_list(io::read_json_file(path), path, host);
}

nlohmann::json lesion_list_json(const std::vector<Lesion>& lesions) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& l : lesions) {
    nlohmann::json item{{"name", l.name}, {"kind", l.kind}, {"diameter_m", l.diameter}, {"center_m", io::json_vector(l.center)}};
    if (!l.organ.empty()) item["organ"] = l.organ;
    list.push_back(item);
  }
  return {{"lesions", list}};
}

}  // namespace robus::sim
