// TUIO 1.1 /tuio/2Dcur touch logs as recorded: SLIP-framed (RFC 1055) OSC
// packets, each optionally a recorder bundle (its time tag = arrival time)
// wrapping the bridge's TUIO bundle. Positions: normalised [0,1] in the raw
// frame -> inches via DeviceGeometry. Format and repairs: docs/touch-formats.md.
#pragma once

#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "handpose/touch/touch_log.hpp"

namespace handpose::io {

enum class TuioTimeSource {
  kAuto,      // recorder time tag when packets are wrapped, else the TUIO bundle's
  kRecorder,  // outermost bundle time tag (the logging host's clock)
  kSource,    // innermost bundle time tag (the bridge's clock)
};

struct TuioReadOptions {
  TuioTimeSource time_source = TuioTimeSource::kAuto;
  // A contact removed and a contact added within this time at most this far
  // apart is one contact (bridge dropout). <= 0 disables.
  double rejoin_gap_s = 0.05;
  double rejoin_distance_in = 0.2;
  // A contact alive this long without a `set` while other contacts get one is
  // stuck: it is ended right after its last update. <= 0 disables.
  double stuck_timeout_s = 3.0;
  // Positions this far outside the screen are clamped (counted); farther: error.
  double outside_tolerance_in = 0.1;
  // Frame times when packets carry no usable time tag: frame index / rate.
  // 0: such a log is an error.
  double fallback_frame_rate_hz = 0.0;
  bool strict = false;  // every repair becomes an InputError instead
};

// What the decoder saw, before repairs (for tests, provenance and sync).
struct TuioStats {
  int packets = 0;             // SLIP frames decoded
  int messages = 0;            // OSC messages, all addresses
  int cur_messages = 0;        // /tuio/2Dcur messages
  int ignored_messages = 0;    // other addresses (e.g. /tuio/2Dblb)
  int frames = 0;              // 2Dcur frames closed by fseq and kept
  int redundant_frames = 0;    // fseq -1
  int first_fseq = -1;
  int last_fseq = -1;
  int empty_alive_frames = 0;  // frames with no contact alive
  int max_concurrent = 0;      // largest alive set
  std::vector<int> session_ids;  // distinct, sorted
  bool recorder_wrapped = false;  // packets are recorder bundles around TUIO bundles
  std::string source;             // first `source` message argument, "" if none
};

// Reads a SLIP-framed TUIO log. Throws InputError naming the file, the packet
// index (0-based) and byte offset for malformed packets; IoError if unreadable.
TouchLog ReadTuioLog(const std::filesystem::path& path, const DeviceGeometry& device,
                     const TuioReadOptions& options = {}, TuioStats* stats = nullptr);

struct TuioWriteOptions {
  std::string source = "handpose-synth";  // `source` message argument; "" omits it
  bool wrap_in_recorder_bundle = true;    // as a logging host records (like the fixture)
  bool full_update = false;  // `set` for every alive contact, not only new or moved ones
  int first_fseq = 1;
  // Unix time of time_s == 0; NaN: log.epoch_unix_s, or 0 when that is NaN too.
  double epoch_unix_s = std::numeric_limits<double>::quiet_NaN();
  // Added to the TUIO bundle time tag only (an unsynchronised bridge clock).
  double source_clock_offset_s = 0.0;
};

// Writes log.frames (or FramesFromEvents(log.events) when empty) as one TUIO
// 1.1 bundle per frame: [source], alive, set..., fseq; messages and bundles are
// built and serialised by liblo, then SLIP-framed. Written atomically.
void WriteTuioLog(const std::filesystem::path& path, const TouchLog& log,
                  const TuioWriteOptions& options = {});

}  // namespace handpose::io
