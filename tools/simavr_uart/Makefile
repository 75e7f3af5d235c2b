# Builds the simavr UART <-> pty bridge against Debian's libsimavr-dev.
CC ?= cc
CFLAGS ?= -O2 -g -Wall -Wextra

build/simavr_uart: simavr_uart.c
	@mkdir -p build
	$(CC) $(CFLAGS) -I/usr/include/simavr -o $@ $< -lsimavr -lutil

.PHONY: clean
clean:
	rm -rf build
