#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# scnn_plugin_tests.sh BUILD_DIR SOURCE_DIR: libtorch only ever comes with the SCNN plugin. No library,
# app or test program of the build links it; --help, an FPFH registration and an SCNN one on the native
# engine map none of it; with the plugin missing, the libtorch engine is an input error (exit 2) that says
# what to do.
set -u
build=$1 source_dir=$2
ex=$source_dir/examples/redkitchen
register=$build/spherenet_register
# Library names, not the word: a checkout's own path may contain "torch".
torch_libs='lib(torch|c10)[^/ ]*[.]so'
# shellcheck source=tests/shell_helpers.sh
source "$(dirname "$0")/shell_helpers.sh"

no_program_links_torch() {
  local f bad=0
  while IFS= read -r f; do
    [ "$(basename "$f")" = libspherenet_scnn.so ] && continue
    if ldd "$f" 2>/dev/null | grep -Eq "$torch_libs"; then echo "  $f links libtorch"; bad=1; fi
  done < <(find "$build" -maxdepth 2 -type f \( -perm -u+x -o -name "*.so*" \) -not -path "*/CMakeFiles/*")
  return $bad
}
torch_files_mapped() {  # torch_files_mapped ARGS...: how many loader lines name a libtorch library
  LD_DEBUG=files "$register" "$@" 2>&1 >/dev/null | grep -Ec "$torch_libs"
}
help_maps_no_torch() { [ "$(torch_files_mapped --help)" -eq 0 ]; }
fpfh_maps_no_torch() {
  [ "$(torch_files_mapped "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh)" -eq 0 ]
}
native_scnn_maps_no_torch() {  # --fp32: the automatic engine is the native one on every CPU
  [ "$(torch_files_mapped "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --fp32 --keypoints 500)" -eq 0 ]
}
missing_plugin_is_exit_2() {
  local out rc
  out=$(SPHERENET_SCNN_PLUGIN=/nonexistent/libspherenet_scnn.so "$register" "$ex/cloud_bin_6.ply" \
        "$ex/cloud_bin_5.ply" --engine libtorch --keypoints 500 2>&1)
  rc=$?
  if [ "$rc" -ne 2 ] || ! grep -q "needs libspherenet_scnn.so.*use --descriptor fpfh" <<<"$out"; then
    echo "  expected exit 2 and the plugin message, got $rc: $out"
    return 1
  fi
}

check "no program of the build links libtorch" no_program_links_torch
check "spherenet_register --help maps no libtorch" help_maps_no_torch
check "an FPFH registration maps no libtorch" fpfh_maps_no_torch
check "an SCNN registration on the native engine maps no libtorch" native_scnn_maps_no_torch
check "a missing plugin is exit 2 with a clear message" missing_plugin_is_exit_2
echo "scnn plugin: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
