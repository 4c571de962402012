// SPDX-License-Identifier: BSD-3-Clause
// Registers SOURCE onto TARGET with FPFH through the installed public API and prints the estimated
// T_target_source (the transform that maps SOURCE points into TARGET's frame) and the trust verdict.
//   register_pair <prefix>/share/spherenet/examples/redkitchen/cloud_bin_{6,5}.ply
#include <spherenet/spherenet.hpp>

#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: register_pair SOURCE TARGET (PLY, PCD or LAS point clouds)\n";
    return 2;
  }
  try {
    const spherenet::RawCloud source = spherenet::read_cloud(argv[1]);
    const spherenet::RawCloud target = spherenet::read_cloud(argv[2]);

    // FPFH needs no model file and no libtorch; DescriptorKind::Scnn uses the bundled learned model. The
    // scale (and every distance that follows it) comes from the clouds.
    spherenet::RegistrationOptions options;
    options.descriptor = spherenet::DescriptorKind::Fpfh;
    const spherenet::RegistrationResult result = spherenet::register_clouds(source.points, target.points, options);

    if (!result.converged) {
      std::cout << "no transform found\n";
      return 1;
    }
    std::cout << "T_target_source =\n" << result.T_target_source << "\n";
    std::cout << "trusted: " << (result.trusted ? "yes" : "no") << " (" << result.diagnostics.trust.inliers << " of "
              << result.num_correspondences << " correspondences agree)\n";
    return result.trusted ? 0 : 1;
  } catch (const spherenet::InputError& e) {  // a missing or malformed file, too few points
    std::cerr << "register_pair: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "register_pair: internal error: " << e.what() << "\n";
    return 3;
  }
}
