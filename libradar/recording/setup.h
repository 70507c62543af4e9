#pragma once
// The measurement set-up (docs/scene.md, "Set-ups"): what a recording says about the rig that
// made it, whoever made it. An import's setup file, a card's config, the stream's hello and
// the recording's attributes hold one; the simulator's options are one plus the simulation's
// own (SimOptions, libradar/sim/simulator.h).
//
// What is and is not here: the receivers are described by their antennas (geometry.rx) and,
// when calibrated, by scene.receiver_constants, the IQ constants the processing may use. The
// IQ imbalance a simulated receiver really has (SimOptions::receivers) is simulation truth,
// as are the noise, the seed, the drag law and the motion: a lab cannot write them down, and
// nothing that processes a recording may read them.
#include <cstddef>
#include <string>

#include "libradar/base/scene.h"

namespace radar {

enum class SampleType { Float32, Int16 };

struct Setup {
  double sample_rate_hz = 200e3;       // [Hz] per channel, finite and > 0
  double carrier_frequency_hz = 10e9;  // [Hz], finite and > 0
  // How the samples are stored and streamed: float32 volts or int16 counts. The scale of the
  // counts is not the set-up's: a card's range, an import's --scale or the simulated signal
  // decides it when the recording starts (RecordingInfo::scale).
  SampleType sample_type = SampleType::Float32;
  Geometry geometry;                   // the antennas, >= 1 receiver, each valid (Geometry::validate)
  Scene scene;                         // bed, projectile, release point; receiver_constants [R] or empty
  std::string description;             // free text, stored in the recording; any string

  std::size_t num_receivers() const { return geometry.rx.size(); }
  // ConfigError naming the first bad field, the rates as `prefix` + name ("setup.sample_rate_hz";
  // a recording's are its attributes, "sample_rate_hz"), geometry and scene as everywhere
  // ("geometry.rx[1]", "scene.gravity_mps2").
  void validate(const std::string& prefix = "setup.") const;
};

}  // namespace radar
