#!/usr/bin/env bash
# Cross-compiles the motor-board firmware for the LM3S6965 (Cortex-M3) with Debian's gcc-arm-none-eabi and
# prints its flash and RAM use. Output in build/firmware-mcu/.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=build/firmware-mcu
mkdir -p "$out"
flags=(-mcpu=cortex-m3 -mthumb -Os -std=c++17 -ffreestanding -fno-exceptions -fno-rtti -fno-threadsafe-statics
       -fno-use-cxa-atexit -ffunction-sections -fdata-sections -Wall -Wextra -Werror -I.)
for source in firmware/board.cpp firmware/mcu/lm3s6965_port.cpp firmware/mcu/startup.cpp; do
  arm-none-eabi-g++ "${flags[@]}" -c "$source" -o "$out/$(basename "$source" .cpp).o"
done
arm-none-eabi-g++ -mcpu=cortex-m3 -mthumb -nostartfiles -nostdlib -Wl,--gc-sections -T firmware/mcu/lm3s6965.ld \
  "$out"/*.o -lc -lgcc -o "$out/aumer-firmware.elf"
arm-none-eabi-objcopy -O binary "$out/aumer-firmware.elf" "$out/aumer-firmware.bin"
arm-none-eabi-size "$out/aumer-firmware.elf" | tee "$out/size.txt"
awk 'NR==2 { printf "firmware-mcu: flash %d bytes (text+data), RAM %d bytes (data+bss) of 262144 / 65536\n", $1+$2, $2+$3 }' "$out/size.txt"
