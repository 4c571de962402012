// SPDX-License-Identifier: BSD-3-Clause
// Registers two clouds given on the command line with FPFH through the installed library.
#include <spherenet/spherenet.hpp>

#include <iostream>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: consumer SOURCE TARGET\n";
    return 2;
  }
  spherenet::RegistrarConfig config;
  config.descriptor = spherenet::DescriptorKind::Fpfh;
  const spherenet::Registrar registrar(config);
  const auto result = registrar.align(spherenet::load_cloud(argv[1]).points, spherenet::load_cloud(argv[2]).points);
  std::cout << "converged " << result.converged << " inliers " << result.num_inliers << "\n"
            << result.T_target_source << "\n";
  return result.converged ? 0 : 1;
}
