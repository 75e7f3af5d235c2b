/*
 * simavr_uart: runs an AVR firmware in simavr, in real time, with UART0 bridged to a
 * pseudo-terminal, so that a host program (pyserial) talks to the real firmware binary.
 *
 *   simavr_uart [-m MCU] [-f HZ] -l LINK [-p PULSES] FIRMWARE.elf
 *
 * LINK is made a symlink to the pty's slave once the device is ready. With -p, every
 * high pulse on PORTB is appended to PULSES as "<t_us> <bit> <width_us>" (emulated
 * time), which is how the tests see the servo signals. SIGTERM or SIGINT stops it
 * cleanly (exit 0); a crashed firmware exits 2.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"

/* The AVR runs in slices of this many microseconds of its own time; between slices
 * the bridge moves bytes and waits for the wall clock, so latency adds up to one slice. */
#define SLICE_US 250
/* Behind the wall clock by more than this (a stalled machine): give up catching up. */
#define MAX_LAG_US 100000

static volatile sig_atomic_t stop_requested;
static void on_signal(int sig) { (void)sig; stop_requested = 1; }

/* simavr's default sleep callback usleep()s through the AVR's sleep; the bridge keeps
 * real time itself, so a sleeping AVR just skips ahead to its next timer event. */
static void no_sleep(avr_t *a, avr_cycle_count_t how_long) { (void)a; (void)how_long; }

static avr_t *avr;
static avr_irq_t *uart_in;
static int master = -1;
static int xon;                      /* the UART can take input bytes */

static uint8_t in_buf[256];          /* read from the pty, not yet given to the UART */
static size_t in_len, in_done;
static uint8_t out_buf[8192];        /* from the UART, not yet written to the pty */
static size_t out_len;
static unsigned long out_dropped;

static FILE *pulses;
static avr_cycle_count_t rise[8];

static void pump_in(void) {
    while (xon && in_done < in_len) avr_raise_irq(uart_in, in_buf[in_done++]);
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)value; (void)param;
    xon = 1;
    pump_in();
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    if (value) xon = 0;
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    if (out_len < sizeof out_buf) out_buf[out_len++] = (uint8_t)value;
    else out_dropped++;  /* nobody reads the pty: drop rather than stall the AVR */
}

static void on_portb(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)param;
    int bit = irq->irq - IOPORT_IRQ_PIN0;
    if (value) {
        rise[bit] = avr->cycle;
    } else if (rise[bit]) {
        double us = 1e6 / avr->frequency;
        fprintf(pulses, "%.1f %d %.2f\n", rise[bit] * us, bit, (avr->cycle - rise[bit]) * us);
        rise[bit] = 0;
    }
}

static void flush_out(void) {
    while (out_len) {
        ssize_t n = write(master, out_buf, out_len);
        if (n <= 0) return;  /* EAGAIN: the pty is full, try again next slice */
        memmove(out_buf, out_buf + n, out_len - n);
        out_len -= n;
    }
}

static void read_in(void) {
    if (in_done < in_len) return;
    ssize_t n = read(master, in_buf, sizeof in_buf);
    in_len = n > 0 ? (size_t)n : 0;
    in_done = 0;
}

static long long now_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1000000LL + ts.tv_nsec / 1000;
}

static int usage(void) {
    fprintf(stderr, "usage: simavr_uart [-m MCU] [-f HZ] -l LINK [-p PULSES] FIRMWARE.elf\n");
    return 64;
}

int main(int argc, char **argv) {
    const char *mcu = "atmega328p", *link_path = NULL, *pulse_path = NULL;
    unsigned long freq = 16000000UL;
    int opt;
    while ((opt = getopt(argc, argv, "m:f:l:p:")) != -1) {
        switch (opt) {
        case 'm': mcu = optarg; break;
        case 'f': freq = strtoul(optarg, NULL, 10); break;
        case 'l': link_path = optarg; break;
        case 'p': pulse_path = optarg; break;
        default: return usage();
        }
    }
    if (optind != argc - 1 || !link_path || freq == 0) return usage();

    /* Die with the parent (a crashed test run must not leave emulators spinning). */
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[optind], &fw) != 0) {
        fprintf(stderr, "simavr_uart: cannot read firmware %s\n", argv[optind]);
        return 1;
    }
    snprintf(fw.mmcu, sizeof fw.mmcu, "%s", mcu);
    fw.frequency = freq;
    avr = avr_make_mcu_by_name(mcu);
    if (!avr) {
        fprintf(stderr, "simavr_uart: unknown MCU %s\n", mcu);
        return 1;
    }
    avr_init(avr);
    avr->log = LOG_WARNING;
    avr->sleep = no_sleep;
    avr_load_firmware(avr, &fw);

    /* No console echo of the UART, and no usleep() when the firmware polls UCSR0A. */
    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_uart_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            on_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            on_xoff, NULL);

    if (pulse_path) {
        pulses = fopen(pulse_path, "w");
        if (!pulses) {
            perror("simavr_uart: pulse file");
            return 1;
        }
        setvbuf(pulses, NULL, _IOLBF, 0);
        for (int b = 0; b < 8; b++)
            avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), b),
                                    on_portb, NULL);
    }

    int slave;
    char slave_name[256];
    if (openpty(&master, &slave, slave_name, NULL, NULL) != 0) {
        perror("simavr_uart: openpty");
        return 1;
    }
    /* Raw from the start: no echo or line editing before the host configures it. The
     * bridge keeps the slave open so that the master never reads EIO between clients. */
    struct termios tio;
    tcgetattr(slave, &tio);
    cfmakeraw(&tio);
    tcsetattr(slave, TCSANOW, &tio);
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    unlink(link_path);
    if (symlink(slave_name, link_path) != 0) {
        perror("simavr_uart: symlink");
        return 1;
    }
    fprintf(stderr, "simavr_uart: %s at %lu Hz, UART0 <-> %s (%s)\n", mcu, freq, slave_name,
            link_path);

    const avr_cycle_count_t slice = (avr_cycle_count_t)freq * SLICE_US / 1000000;
    long long t0 = now_us();
    avr_cycle_count_t c0 = avr->cycle;
    int rc = 0;
    while (!stop_requested) {
        avr_cycle_count_t end = avr->cycle + slice;
        while (avr->cycle < end) {
            int state = avr_run(avr);
            if (state == cpu_Done || state == cpu_Crashed) {
                fprintf(stderr, "simavr_uart: firmware %s at cycle %llu\n",
                        state == cpu_Crashed ? "crashed" : "stopped",
                        (unsigned long long)avr->cycle);
                rc = 2;
                goto out;
            }
        }
        flush_out();

        /* Wait for the wall clock to catch up with the AVR, waking early for input
         * only while the UART can take it (otherwise poll would spin). */
        for (;;) {
            long long ahead = (long long)((avr->cycle - c0) * 1000000ULL / freq) - (now_us() - t0);
            if (ahead < -MAX_LAG_US) {
                t0 = now_us();
                c0 = avr->cycle;
            }
            read_in();
            pump_in();
            if (ahead <= 0 || stop_requested) break;
            struct pollfd pfd = {master, POLLIN, 0};
            int want_input = xon && in_done >= in_len;
            struct timespec ts = {ahead / 1000000, (ahead % 1000000) * 1000};
            ppoll(&pfd, want_input ? 1 : 0, &ts, NULL);
        }
    }
out:
    flush_out();
    if (out_dropped) fprintf(stderr, "simavr_uart: dropped %lu output bytes\n", out_dropped);
    unlink(link_path);
    avr_terminate(avr);
    return rc;
}
