#pragma once
// Turns a recording journal into a robus session, streaming: the journal is read record by
// record and every sample is appended to the session file as it is read (io::SessionWriter),
// so the conversion holds one image and one chunk per stream whatever the recording's length.
//
// Raw marker poses become probe poses in the phantom frame; raw F/T readings become the force
// the probe applies on the tissue in the phantom frame (the probe orientation interpolated at
// each F/T sample, from a second cursor over the journal's poses); images get their
// image-to-probe calibration; narration lines become labelled time ranges. Samples keep their
// host stamps `t` and device stamps `t_device`.
//
// Pose dropouts are status entries, as PLUS marks invalid transforms: a pose the tracker sent
// as invalid is an INVALID sample (status 0), and so is every nominal tracker period of a gap
// in the pose stream (ConversionOptions::dropout_periods), so a reader sees where the tracker
// lost the probe, not only fewer samples.
//
// The journal is only read: a conversion that fails, is interrupted or killed leaves it intact
// and leaves no session behind (the session is renamed into place at the end), so converting
// the same journal again gives the same session.
#include <cstdint>
#include <functional>
#include <string>

#include "io/session.h"
#include "io/session_writer.h"
#include "record/journal.h"

namespace robus::record {

struct ConversionOptions {
  io::SessionWriterOptions writer;   // compression of the session's datasets
  // A gap between consecutive poses longer than this many nominal tracker periods (the mean of
  // the last `period_window` intervals, on the tracker's clock when its poses carry stamps) and
  // longer than `min_dropout_s` is a dropout: each missing period becomes an INVALID entry.
  double dropout_periods = 3.0;
  double min_dropout_s = 0.1;
  std::size_t period_window = 64;
  // Called every few MB with (journal bytes read, journal bytes in all).
  std::function<void(std::uint64_t, std::uint64_t)> progress;
  // Polled between records: true stops the conversion (RuntimeFailure), nothing is written.
  std::function<bool()> interrupted;
};

struct ConversionReport {
  std::size_t wrench_samples = 0, pose_samples = 0, images = 0, annotations = 0, events = 0;
  std::size_t pose_dropout_entries = 0;     // INVALID entries filling gaps in the pose stream
  std::size_t invalid_poses = 0;            // INVALID entries in all (sent invalid + gaps)
  std::size_t dropped_out_of_order = 0;     // samples whose host stamp went back (not expected)
  std::size_t images_dropped_other_size = 0;
  double last_t_s = 0.0;          // latest host stamp of any sample
  double seconds = 0.0;           // wall-clock time of the conversion (filled by the recorder)
  double cpu_seconds = 0.0;       // CPU time of the conversion (filled by the recorder)
  bool clean_stop = false;        // the journal ends with the recorder's stats record
  std::string tail_problem;       // what a crash left at the end of the journal
};

// Converts `journal` into the session file `output` (refused when it exists, unless `force`).
// InputError when the journal is not one; RuntimeFailure when interrupted.
ConversionReport convert_journal(const std::string& journal, const std::string& output, bool force,
                                 const ConversionOptions& options = {});

// Narration grammar, one line typed on stdin per entry:
//   "ORGAN [PLANE]: text"  starts a labelled range (ends at the next range line or "end")
//   "end" | "-" | "."      closes the open range (a transition follows)
//   anything else          a point note (t_start == t_end) that does not close the range
std::vector<io::Annotation> narration_to_annotations(const std::vector<JournalContents::Note>& lines, double t_end);

}  // namespace robus::record
