// arm_servo: low-level controller of the aerial manipulator's arm (thesis Ch. 7).
//
// An Arduino Nano (ATmega328P, 16 MHz) reads newline-terminated commands from the
// serial port, a command letter followed by integer arguments, dispatches them in a
// switch, and drives two link servos (Hitec HS-77BB) and a gripper servo with a rate
// limiter. The protocol is specified in docs/hardware-protocol.md (version 1.0); the
// host side is cooplift.hardware.ArmClient.
//
// Pins: joint 1 on D9 (PB1), joint 2 on D10 (PB2), gripper on D11 (PB3).
//
// Only the Arduino core's init(), main() and millis() (Timer0) are used. The UART and
// the servo pulses have their own small drivers below: the core's HardwareSerial drops
// bytes silently when its buffer is full, and the protocol must report a damaged line
// instead of executing it; Debian's arduino-core-avr ships no Servo library.

#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <util/atomic.h>
#include <stdint.h>
#include <string.h>

#define PROTO_MAJOR 1
#define PROTO_MINOR 0

#define BAUD 115200UL
#define LINE_MAX 40          // characters per line, not counting '\n' and '\r'
#define RX_SIZE 128          // UART ring buffers, powers of two
#define TX_SIZE 128

#define NSERVO 3
#define FRAME_TICKS 40000U   // 20 ms servo frame in Timer1 ticks of 0.5 us
#define RATE_MIN_DPS 1
#define RATE_MAX_DPS 375     // HS-77BB no-load speed at 4.8 V: 0.16 s / 60 deg
#define RATE_DEFAULT_DPS 180
#define WDT_DEFAULT_MS 1000U
#define WDT_MIN_MS 50
#define WDT_MAX_MS 60000L

// Status flags reported by Q.
#define FLAG_MOVING 1
#define FLAG_WDT 2           // the watchdog tripped; holding since
#define FLAG_STOPPED 4       // X was received; holding since

// Angles are kept in centidegrees so that the rate limiter's step per frame,
// rate [deg/s] * 0.02 s = 2 * rate [cdeg], is an exact integer.
struct ServoSpec {
  int16_t min_cdeg, max_cdeg;  // travel limits
  uint16_t zero_ticks;         // pulse at 0 deg, Timer1 ticks (2 per us)
};

// HS-77BB: 1500 us neutral, 10 us per degree, so +/-90 deg is 600..2400 us.
// Gripper: 0 deg (open, 1050 us) to 90 deg (closed, 1950 us); commanded in percent.
static const ServoSpec SPEC[NSERVO] = {
  {-9000, 9000, 3000},
  {-9000, 9000, 3000},
  {0, 9000, 2100},
};

static int16_t pos[NSERVO];        // rate-limited position, cdeg
static int16_t tgt[NSERVO];        // target, cdeg
static uint16_t step_cdeg[NSERVO]; // rate limit, cdeg per frame
static volatile uint16_t pulse_ticks[NSERVO];
static volatile uint8_t frames;    // incremented by the servo ISR every 20 ms
static uint8_t frames_done;

static uint8_t flags;
static bool wdt_armed;
static uint16_t wdt_ms = WDT_DEFAULT_MS;
static uint32_t last_cmd_ms;

// ---------------------------------------------------------------- UART driver

static volatile uint8_t rx_buf[RX_SIZE], rx_head, rx_tail;
static volatile bool rx_lost;      // a byte was dropped; a NUL marker is pending
static volatile uint8_t tx_buf[TX_SIZE], tx_head, tx_tail;

static void uart_init() {
  UCSR0A = _BV(U2X0);
  UBRR0 = (F_CPU / 4 / BAUD - 1) / 2;  // 16 -> 117647 baud, 2.1 % off, as the Arduino core
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

// A lost byte (ring full) or a framing/overrun error puts a NUL into the stream at
// that point: NUL is never valid in the protocol, so the damaged line is answered
// with ERR 6 LOST instead of being executed with missing characters.
ISR(USART_RX_vect) {
  bool bad = UCSR0A & (_BV(FE0) | _BV(DOR0));
  uint8_t c = UDR0;
  if (bad) c = 0;
  uint8_t next = (rx_head + 1) & (RX_SIZE - 1);
  if (rx_lost && next != rx_tail) {
    rx_buf[rx_head] = 0;
    rx_head = next;
    next = (rx_head + 1) & (RX_SIZE - 1);
    rx_lost = false;
  }
  if (next == rx_tail) {
    rx_lost = true;
    return;
  }
  rx_buf[rx_head] = c;
  rx_head = next;
}

static bool uart_getc(uint8_t *c) {
  if (rx_head == rx_tail) return false;
  *c = rx_buf[rx_tail];
  rx_tail = (rx_tail + 1) & (RX_SIZE - 1);
  return true;
}

ISR(USART_UDRE_vect) {
  UDR0 = tx_buf[tx_tail];
  tx_tail = (tx_tail + 1) & (TX_SIZE - 1);
  if (tx_tail == tx_head) UCSR0B &= ~_BV(UDRIE0);
}

// Blocks while the ring is full: replies are never dropped, and the host's
// flow control (docs/hardware-protocol.md) keeps the receive side from overflowing.
static void uart_putc(char c) {
  uint8_t next = (tx_head + 1) & (TX_SIZE - 1);
  while (next == tx_tail) {
  }
  tx_buf[tx_head] = c;
  // UCSR0B is beyond sbi's reach: without the lock, the handler could empty the ring
  // and clear UDRIE0 between our read and write of it, and then send a stale byte.
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    tx_head = next;
    UCSR0B |= _BV(UDRIE0);
  }
}

static void uart_puts(const char *s) {
  while (*s) uart_putc(*s++);
}

static void uart_putint(int32_t v) {
  char buf[12];
  uint8_t n = 0;
  uint32_t u = v < 0 ? -(uint32_t)v : (uint32_t)v;
  do {
    buf[n++] = '0' + u % 10;
    u /= 10;
  } while (u);
  if (v < 0) uart_putc('-');
  while (n) uart_putc(buf[--n]);
}

// --------------------------------------------------------------- servo driver

// PORTB bit of each servo (D9, D10, D11); the last entry stands for the frame gap.
static const uint8_t PIN_MASK[NSERVO + 1] = {_BV(PB1), _BV(PB2), _BV(PB3), 0};

// Timer1 runs free at 0.5 us per tick; compare A ends one pulse and starts the
// next, servo by servo, then waits out the rest of the 20 ms frame. Both edges are
// one write on one code path, so a pulse's width is off only by how much later one
// of its two handler runs started than the other (another interrupt: a few us).

ISR(TIMER1_COMPA_vect) {
  static uint8_t ch = NSERVO;  // servo whose pulse is running; NSERVO = frame gap
  static uint16_t frame_start;
  uint8_t next = ch == NSERVO ? 0 : ch + 1;
  PORTB = (PORTB & ~PIN_MASK[ch]) | PIN_MASK[next];  // same path for every edge
  ch = next;
  if (ch == 0) {
    frame_start = OCR1A;
    frames++;
  }
  OCR1A = ch < NSERVO ? OCR1A + pulse_ticks[ch] : frame_start + FRAME_TICKS;
}

static uint16_t ticks_of(uint8_t i, int16_t cdeg) {
  return SPEC[i].zero_ticks + cdeg / 5;  // 10 us per deg = 0.2 ticks per cdeg
}

static void servo_init() {
  for (uint8_t i = 0; i < NSERVO; i++) {
    pos[i] = tgt[i] = SPEC[i].min_cdeg > 0 ? SPEC[i].min_cdeg : 0;
    step_cdeg[i] = 2 * RATE_DEFAULT_DPS;
    pulse_ticks[i] = ticks_of(i, pos[i]);
    DDRB |= PIN_MASK[i];
  }
  TCCR1A = 0;
  TCCR1B = _BV(CS11);  // clk/8
  OCR1A = TCNT1 + 100;
  TIFR1 = _BV(OCF1A);
  TIMSK1 = _BV(OCIE1A);
}

// Rate limiter, once per servo frame (the servo cannot see faster changes anyway).
static void servo_step() {
  for (uint8_t i = 0; i < NSERVO; i++) {
    int16_t d = tgt[i] - pos[i];
    int16_t s = step_cdeg[i];
    pos[i] += d > s ? s : (d < -s ? -s : d);
    uint16_t t = ticks_of(i, pos[i]);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { pulse_ticks[i] = t; }
  }
}

static void hold() {
  for (uint8_t i = 0; i < NSERVO; i++) tgt[i] = pos[i];
  wdt_armed = false;
}

// ---------------------------------------------------------------- protocol

enum Err { E_UNKNOWN = 1, E_SYNTAX, E_ARGS, E_INDEX, E_LONG, E_LOST };
static const char *const ERR_NAME[] = {"", "UNKNOWN", "SYNTAX", "ARGS", "INDEX", "LONG", "LOST"};

static char line[LINE_MAX + 1];
static uint8_t line_len;
static bool line_long, line_lost;
static int32_t tag;  // -1: the command carried no tag

static void reply_end() {
  if (tag >= 0) {
    uart_puts(" #");
    uart_putint(tag);
  }
  uart_putc('\n');
}

static void reply_err(uint8_t code) {
  uart_puts("ERR ");
  uart_putint(code);
  uart_putc(' ');
  uart_puts(ERR_NAME[code]);
  reply_end();
}

// Starts an OK/CL reply: "<status> <letter>".
static void reply_head(bool clamped, char cmd) {
  uart_puts(clamped ? "CL " : "OK ");
  uart_putc(cmd);
}

static void reply_val(int32_t v) {
  uart_putc(' ');
  uart_putint(v);
}

static bool is_sep(char c) { return c == ' ' || c == ',' || c == '\t'; }
static bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Parses an optionally signed decimal integer at *p. Magnitudes past 999999 saturate
// there (and are then clamped like any out-of-range value) so nothing overflows.
static bool parse_int(const char **p, int32_t *out) {
  const char *s = *p;
  bool neg = false;
  if (*s == '+' || *s == '-') neg = *s++ == '-';
  if (!is_digit(*s)) return false;
  int32_t v = 0;
  while (is_digit(*s)) {
    if (v < 999999L) v = v * 10 + (*s - '0');
    if (v > 999999L) v = 999999L;
    s++;
  }
  *out = neg ? -v : v;
  *p = s;
  return true;
}

static int32_t clamp(int32_t v, int32_t lo, int32_t hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

// Rounds cdeg to the protocol's decidegrees (half away from zero).
static int32_t to_ddeg(int16_t cdeg) {
  return cdeg >= 0 ? (cdeg + 5) / 10 : -((5 - cdeg) / 10);
}

// Sets servo i's target from a value in its protocol unit; returns true if clamped.
static bool set_target(uint8_t i, int32_t cdeg) {
  int32_t c = clamp(cdeg, SPEC[i].min_cdeg, SPEC[i].max_cdeg);
  tgt[i] = c;
  return c != cdeg;
}

static void motion_command() {
  flags &= ~(FLAG_WDT | FLAG_STOPPED);
  wdt_armed = true;
}

static void execute() {
  tag = -1;
  if (line_lost) return reply_err(E_LOST);
  if (line_long) return reply_err(E_LONG);
  line[line_len] = 0;
  if (line_len == 0) return;  // empty lines are ignored: a host may send one to resync

  // Optional trailing tag " #<0..65535>", echoed in the reply.
  char *hash = strchr(line, '#');
  if (hash) {
    const char *p = hash + 1;
    int32_t t;
    if (!is_digit(hash[1]) || !parse_int(&p, &t) || *p || t > 65535) {
      return reply_err(E_SYNTAX);
    }
    tag = t;
    *hash = 0;
  }

  char cmd = line[0];
  if (cmd >= 'a' && cmd <= 'z') cmd -= 'a' - 'A';
  uint8_t want;
  switch (cmd) {
    case 'J': case 'P': case 'S': want = 2; break;
    case 'G': case 'W': want = 1; break;
    case 'Q': case 'V': case 'X': want = 0; break;
    default: return reply_err(E_UNKNOWN);
  }

  int32_t arg[3];
  uint8_t argc = 0;
  const char *p = line + 1;
  for (;;) {
    while (is_sep(*p)) p++;
    if (!*p) break;
    int32_t v;
    if (!parse_int(&p, &v) || (*p && !is_sep(*p))) return reply_err(E_SYNTAX);
    if (argc == 3) return reply_err(E_ARGS);
    arg[argc++] = v;
  }
  if (argc != want) return reply_err(E_ARGS);

  bool cl = false;
  switch (cmd) {
    case 'J': {  // J <joint 1|2> <angle, 0.1 deg>
      if (arg[0] < 1 || arg[0] > 2) return reply_err(E_INDEX);
      uint8_t i = arg[0] - 1;
      cl = set_target(i, arg[1] * 10);
      motion_command();
      reply_head(cl, cmd);
      reply_val(arg[0]);
      reply_val(tgt[i] / 10);
      break;
    }
    case 'P': {  // P <angle 1> <angle 2>, both joints at once
      cl = set_target(0, arg[0] * 10);
      cl |= set_target(1, arg[1] * 10);
      motion_command();
      reply_head(cl, cmd);
      reply_val(tgt[0] / 10);
      reply_val(tgt[1] / 10);
      break;
    }
    case 'G': {  // G <closure, percent>
      int32_t pct = clamp(arg[0], 0, 100);
      cl = pct != arg[0];
      set_target(2, pct * 90);
      motion_command();
      reply_head(cl, cmd);
      reply_val(pct);
      break;
    }
    case 'S': {  // S <servo 1|2|3> <rate limit, deg/s>
      if (arg[0] < 1 || arg[0] > NSERVO) return reply_err(E_INDEX);
      int32_t dps = clamp(arg[1], RATE_MIN_DPS, RATE_MAX_DPS);
      cl = dps != arg[1];
      step_cdeg[arg[0] - 1] = 2 * dps;
      reply_head(cl, cmd);
      reply_val(arg[0]);
      reply_val(dps);
      break;
    }
    case 'W': {  // W <watchdog timeout, ms>; 0 disables it
      int32_t ms = arg[0] == 0 ? 0 : clamp(arg[0], WDT_MIN_MS, WDT_MAX_MS);
      cl = ms != arg[0];
      wdt_ms = ms;
      reply_head(cl, cmd);
      reply_val(ms);
      break;
    }
    case 'Q': {  // Q -> positions, targets (joints 0.1 deg, gripper percent), flags
      uint8_t f = flags;
      for (uint8_t i = 0; i < NSERVO; i++) {
        if (pos[i] != tgt[i]) f |= FLAG_MOVING;
      }
      reply_head(false, cmd);
      reply_val(to_ddeg(pos[0]));
      reply_val(to_ddeg(pos[1]));
      reply_val((pos[2] + 45) / 90);
      reply_val(tgt[0] / 10);
      reply_val(tgt[1] / 10);
      reply_val((tgt[2] + 45) / 90);
      reply_val(f);
      break;
    }
    case 'V':
      reply_head(false, cmd);
      reply_val(PROTO_MAJOR);
      reply_val(PROTO_MINOR);
      break;
    case 'X':
      hold();
      flags = (flags & ~FLAG_WDT) | FLAG_STOPPED;
      reply_head(false, cmd);
      break;
  }
  reply_end();
  last_cmd_ms = millis();  // any valid command shows the host is alive
}

static void receive() {
  uint8_t c;
  while (uart_getc(&c)) {
    if (c == '\n') {
      execute();
      line_len = 0;
      line_long = line_lost = false;
    } else if (c == '\r') {
      // CRLF hosts are welcome
    } else if (c == 0 || c >= 0x80) {
      line_lost = true;  // lost/garbled byte marker (see the RX ISR), or not ASCII
    } else if (line_len < LINE_MAX) {
      line[line_len++] = c;
    } else {
      line_long = true;  // keep discarding up to the newline, then report once
    }
  }
}

static void watchdog() {
  if (wdt_armed && wdt_ms && millis() - last_cmd_ms >= wdt_ms) {
    hold();
    flags |= FLAG_WDT;
    uart_puts("! WDT\n");
  }
}

void setup() {
  set_sleep_mode(SLEEP_MODE_IDLE);
  uart_init();
  servo_init();
  uart_puts("! BOOT ");
  uart_putint(PROTO_MAJOR);
  uart_putc(' ');
  uart_putint(PROTO_MINOR);
  uart_putc('\n');
}

void loop() {
  receive();
  uint8_t f = frames;
  while (frames_done != f) {
    servo_step();
    frames_done++;
  }
  watchdog();
  // Idle until the next interrupt (a received byte, a servo edge, or the 1 ms millis()
  // tick). Interrupts stay off between the check and the sleep, and the instruction
  // after sei() always runs, so a byte arriving in between cannot be slept over.
  cli();
  if (rx_head == rx_tail && frames == frames_done) {
    sleep_enable();
    sei();
    sleep_cpu();
    sleep_disable();
  }
  sei();
}
