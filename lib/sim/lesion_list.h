#pragma once
// A lesion list: the lesions a user or a test places in the digital phantom (kind, diameter,
// centre, host organ) instead of its default five (Phantom::default_lesions()).
// File format: schemas/lesion-list.schema.json, phantom frame, metres:
//   {"lesions": [{"name": "cyst_a", "kind": "cyst", "diameter_m": 0.014,
//                 "center_m": [-0.078, 0.060, 0.018], "organ": "left_kidney"}, ...]}
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/phantom.h"

namespace robus::sim {

// The tissue a lesion of `kind` ("echogenic", "cyst", "hypoechoic") is made of; false for an
// unknown kind.
bool lesion_tissue(const std::string& kind, Tissue* tissue);

// Parses a lesion list document. `path` names the source in messages. Throws InputError (exit
// 2) when the document does not match the schema, a kind is unknown, a name repeats, or a
// lesion's centre is not inside the body of `host` (the phantom's geometry; its own lesions
// are not used) or -- when its organ is given -- not inside
// that organ (the organ's name must be one of the phantom's organs or "soft_tissue"). A lesion
// without a name is called KIND_N (N its 1-based position); without an organ, its organ is the
// one its centre lies in (soft_tissue in none).
std::vector<Lesion> parse_lesion_list(const nlohmann::json& doc, const std::string& path,
                                      const Phantom& host = Phantom());

// Reads and parses a lesion list file (InputError naming the file on any problem).
std::vector<Lesion> read_lesion_list(const std::string& path, const Phantom& host = Phantom());

// The lesion list of a phantom as a document of the same schema (round-trips).
nlohmann::json lesion_list_json(const std::vector<Lesion>& lesions);

}  // namespace robus::sim
