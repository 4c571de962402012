// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Umbrella header: everything a user needs to register two clouds.
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/keypoints.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/setup.hpp>
#include <spherenet/types.hpp>
