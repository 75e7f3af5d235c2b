# Builds arm_servo for the Arduino Nano (ATmega328P, 16 MHz) with Debian's arduino-mk
# against Debian's arduino-core-avr, gcc-avr and avr-libc (firmware/install-deps.sh).
#
#   make                       -> build/arm_servo.elf, build/arm_servo.hex, size report
#   make upload MONITOR_PORT=/dev/ttyUSB0   (or avrdude by hand: docs/hardware.md)

ARDUINO_DIR ?= /usr/share/arduino
BOARD_TAG = nano
# "atmega328" is the Nano with the Optiboot bootloader (115200 baud upload);
# older clones need BOARD_SUB=atmega328old (57600 baud).
BOARD_SUB ?= atmega328
TARGET = arm_servo
OBJDIR = build
ARDUINO_QUIET = 1
# Debian's gcc-avr 5.4 does not define DECIMAL_DIG in C++ mode, which the core's
# WString.cpp (arduino-core-avr 1.8.7) needs; the firmware never uses String.
CPPFLAGS = -DDECIMAL_DIG=__DECIMAL_DIG__

# The Nano's bootloader takes the top 2 KiB of the 32 KiB flash.
FLASH_LIMIT = 30720
RAM_LIMIT = 2048

# Debian keeps avrdude.conf in /etc (arduino-mk would look under /usr/etc).
AVRDUDE_CONF ?= /etc/avrdude.conf

include $(ARDUINO_DIR)/Arduino.mk

all: size-report

# One machine-readable line (the tests parse it), and a failure past the limits.
.PHONY: size-report
size-report: $(TARGET_ELF)
	@set -- `$(SIZE) -A $(TARGET_ELF) | awk '/^\.text|^\.data/ {f += $$2} /^\.data|^\.bss|^\.noinit/ {r += $$2} END {print f, r}'`; \
	echo "arm_servo size: flash=$$1/$(FLASH_LIMIT) bytes ram=$$2/$(RAM_LIMIT) bytes (static; the stack uses the rest)"; \
	test $$1 -le $(FLASH_LIMIT) || { echo "flash over the limit" >&2; exit 1; }; \
	test $$2 -le $(RAM_LIMIT) || { echo "RAM over the limit" >&2; exit 1; }
