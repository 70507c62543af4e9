#pragma once
// One run of a campaign (`radar analyze campaign`, docs/analysis.md): a recording processed
// and its drag law fitted, a result file (a `radar dem run`'s, or a processed recording's)
// fitted as it is, or a trajectory CSV fitted by the same code; the table's rows are
// files/campaign_table.h's.
#include <string>
#include <vector>

#include "libradar/files/campaign_table.h"
#include "libradar/fit/drag_fit.h"
#include "libradar/process/pipeline.h"

namespace radar {

struct CampaignRunOptions {
  ProcessOptions process = ProcessOptions::preset(ProcessOptions::Mode::Accurate);
  DragFitOptions drag;
  bool redo = false;  // false: a run whose result already holds /drag is read, not redone
};

// Processes the recording into out_dir/<name>-result.h5, fits the drag law into its /drag and
// writes out_dir/<name>-model.csv. Never throws for the run's own faults: they become the
// row's status (one failing run does not stop a campaign).
CampaignRow campaign_run(const std::string& recording, const std::string& out_dir, const CampaignRunOptions& opt);

// A result file given as a run: never reprocessed nor written (its /drag untouched), its drag
// law fitted into the row and out_dir/<name>-model.csv; the source from the result
// (result_source). A DEM run's impact speed and time are held at the result's (the engine's,
// exact: refine_impact off), a radar run's refined as analyze drag does. The fall height: a
// DEM run's is the one its contact speed implies, v^2 / 2g (its sphere starts just above the
// bed); a radar run's is its scene's release height. Never throws for the run's own faults.
// `fit`, if given, receives the fit (for the campaign's notes: accelerating, still moving).
CampaignRow campaign_result_run(const std::string& result, const std::string& out_dir, const DragFitOptions& opt,
                                DragFitResult* fit = nullptr);

// The drag law on one run's penetration given directly (a trajectory CSV): the row and its
// model CSV in out_dir; `fit` as above.
CampaignRow campaign_row(const PenetrationData& d, const std::string& source, const std::string& out_dir,
                         const DragFitOptions& opt, DragFitResult* fit = nullptr);

// A trajectory CSV (trajectory_csv.h) as a penetration: mass, g and lambda from the scene, the
// contact where the depth first reaches 0, the impact speed from the CSV's speed column or
// the depth's slope over the millisecond before.
struct IntruderTrajectory;
PenetrationData penetration_from_csv(const IntruderTrajectory& t, const Scene& scene);
// The same from the files: the trajectory CSV and a scene JSON (docs/scene.md) for mass, g,
// lambda and the contact height.
PenetrationData penetration_from_csv(const std::string& csv_path, const std::string& scene_json);

// The data and the fitted law, for the figures: t_s (after contact), z_m, v_mps, z_model_m,
// v_model_mps; written atomically.
void write_drag_model_csv(const std::string& path, const DragFitResult& fit);

// The campaign's laws over its ok runs, in words: z_max against h and against H (power laws,
// with the 1/3 and 1/2 exponents tested), gamma against the impact speed (saturating) and
// kappa against it (a line), each saying how many runs of each source it fitted. A law the
// runs cannot support is said so, not fitted.
std::string campaign_summary(const std::vector<CampaignRow>& rows);

}  // namespace radar
