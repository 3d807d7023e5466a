#!/usr/bin/env bash
# fw_size.sh FLASH_MAX RAM_MAX ELF...: prints flash and static RAM of each ELF (from avr-size -A)
# and fails if one exceeds the limits. flash = .text + .data, RAM = .data + .bss + .noinit.
set -euo pipefail
flash_max=$1 ram_max=$2
shift 2
status=0
for elf in "$@"; do
  read -r text data bss noinit < <(avr-size -A "$elf" | awk '
    $1==".text"{t=$2} $1==".data"{d=$2} $1==".bss"{b=$2} $1==".noinit"{n=$2}
    END{printf "%d %d %d %d\n", t, d, b, n}')
  flash=$((text + data)) ram=$((data + bss + noinit))
  verdict=ok
  if (( flash > flash_max || ram > ram_max )); then verdict=TOO-BIG; status=1; fi
  awk -v n="$(basename "$elf" .elf)" -v f="$flash" -v fm="$flash_max" -v r="$ram" -v rm="$ram_max" -v v="$verdict" \
    'BEGIN { printf "%-14s flash %6d / %d B (%4.1f %%)   static RAM %5d / %d B (%4.1f %%)   %s\n", n, f, fm, 100*f/fm, r, rm, 100*r/rm, v }'
done
exit $status
