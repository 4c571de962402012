#pragma once
// SPDX-License-Identifier: BSD-3-Clause
// The pipeline flags spherenet_register and spherenet_benchmark share, declared once so that both apps spell
// every concept the same way.
#include "cli_args.hpp"

#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/setup.hpp>

#include <string>

namespace spherenet::cli {

/// The registration settings as the flags give them; registration_options() turns them into the library's.
struct PipelineOptions {
  RegistrarConfig config;
  std::string descriptor = "scnn";
  std::string estimator = to_string(RegistrarConfig{}.estimator);
  std::string front_end = front_end_name(kDefaultFrontEnd);
  std::string radius = "auto", preset;
  std::string engine = to_string(NetworkEngine::Auto);
  bool bf16 = false, fp32 = false, no_mutual = false;
};

/// spherenet_register's pipeline flags: the user-level ones (--preset, --radius, --descriptor, --model,
/// --keypoints, --estimator, --threshold, --icp, --seed, --threads) and the expert ones (declare_expert_flags).
void declare_pipeline_flags(Parser& p, PipelineOptions& o);
/// --estimator and --threshold, in the section in effect.
void declare_estimate_choice_flags(Parser& p, PipelineOptions& o);
/// The expert settings both apps share, each in its expert section: describe (voxels, network), estimate
/// (matching, RANSAC, MAC, verification, free space) and the trust rule.
void declare_expert_flags(Parser& p, PipelineOptions& o);

/// The choice texts into `o.config`, and the cross-flag rules (--bf16 / --fp32).
void finish_pipeline(PipelineOptions& o);
/// Which scale-dependent settings were given (on the command line or in --config).
ExplicitSettings explicit_settings(const Parser& p);
/// The flags' variables set to `config` (choices as their texts).
void adopt_config(const RegistrarConfig& config, PipelineOptions& o);
/// The flags' variables set to what the library resolved (scale, model, every distance), so that
/// --write-config writes the run's own settings (R as a number): --config of that file repeats the run.
void adopt_resolved(const RunSetup& setup, PipelineOptions& o);
/// finish_pipeline, then the library's user tier: the user-level choices, the expert settings in `advanced`
/// and which of those were given.
RegistrationOptions registration_options(const Parser& p, PipelineOptions& o);

}  // namespace spherenet::cli
