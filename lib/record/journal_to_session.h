#pragma once
// Turns a recording journal into a robus session: raw marker poses become probe poses in the
// phantom frame, raw F/T readings become the force the probe applies on the tissue in the
// phantom frame (the probe pose interpolated at each F/T sample), images get their
// image-to-probe calibration, narration lines become labelled time ranges. Samples keep their
// host stamps `t` and device stamps `t_device`.
#include <string>

#include "io/session.h"
#include "record/journal.h"

namespace robus::record {

struct ConversionReport {
  std::size_t wrench_samples = 0, pose_samples = 0, images = 0, annotations = 0, events = 0;
  double last_t_s = 0.0;          // latest host stamp of any sample
  bool clean_stop = false;        // the journal ends with the recorder's stats record
  std::string tail_problem;       // what a crash left at the end of the journal
};

io::Session journal_to_session(const JournalContents& journal, ConversionReport* report = nullptr);

// Narration grammar, one line typed on stdin per entry:
//   "ORGAN [PLANE]: text"  starts a labelled range (ends at the next range line or "end")
//   "end" | "-" | "."      closes the open range (a transition follows)
//   anything else          a point note (t_start == t_end) that does not close the range
std::vector<io::Annotation> narration_to_annotations(const std::vector<JournalContents::Note>& lines, double t_end);

}  // namespace robus::record
