#!/usr/bin/env bash
# Builds the Cortex-M4F firmware_sim and runs it on QEMU's mps2-an386. Installs nothing: it needs
# arm-none-eabi-g++ (gcc-arm-none-eabi, libnewlib-arm-none-eabi, libstdc++-arm-none-eabi-newlib),
# qemu-system-arm and Eigen 3.4 (Debian's libeigen3-dev or pip's cmeel-eigen).
# Output: the firmware's semihosting output on stdout (`k E_p` lines, then `# ` lines); exit status
# that of the firmware (0: ok), 124 if QEMU was stopped by the time limit, 77 if a tool is missing.
# Environment: IPILC_M4_BUILD (build directory), IPILC_M4_TIMEOUT (seconds, default 120),
# IPILC_PYTHON (the Python whose site-packages may hold cmeel-eigen), IPILC_M4_IMAGE (ipilc-m4,
# the default, baseline, adaptive, constrained: case 2 with actuator limits, the sample QP, or
# wood-berry: the multivariable Wood-Berry column, 2 outputs and 2 inputs, like `firmware_sim
# --case wood-berry --float`; wood-berry-box: the column with each input within 5 % of its steady
# value, like `firmware_sim --case wood-berry --box --float`; wood-berry-limited: the column with
# y2 >= -1.02, like `firmware_sim --case wood-berry --y-min -inf,-1.02 --float`).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="${IPILC_M4_BUILD:-$root/build/cortex-m4}"

for tool in arm-none-eabi-g++ arm-none-eabi-size qemu-system-arm make timeout; do
  command -v "$tool" > /dev/null || { echo "cortex-m4/run.sh: $tool not found" >&2; exit 77; }
done

eigen=""
py="${IPILC_PYTHON:-$(command -v python3 || command -v python || true)}"
purelib="$([ -z "$py" ] || "$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])' 2> /dev/null || true)"
for dir in /usr/include/eigen3 "$purelib/cmeel.prefix/include/eigen3"; do
  if [ -f "$dir/Eigen/Core" ]; then eigen="$dir"; break; fi
done
[ -n "$eigen" ] || { echo "cortex-m4/run.sh: Eigen 3.4 not found (libeigen3-dev or cmeel-eigen)" >&2; exit 77; }

make -s -C "$here" BUILD="$build" EIGEN="$eigen" -j2 all >&2
# -icount shift=10: every instruction advances virtual time by 2^10 ns, so SysTick (25 MHz core
# clock on this board) counts 25.6 ticks per instruction; the firmware divides it out.
timeout "${IPILC_M4_TIMEOUT:-120}" qemu-system-arm -M mps2-an386 -nographic -semihosting \
  -icount shift=10 -kernel "$build/${IPILC_M4_IMAGE:-ipilc-m4}.elf" < /dev/null
