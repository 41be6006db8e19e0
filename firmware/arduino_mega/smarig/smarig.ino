/*
 * smarig firmware for the Arduino Mega 2560: serial line protocol version 1
 * (docs/protocol.md in the smarig repository is the contract this implements).
 *
 * Pin map (also in docs/firmware.md and in the hello reply):
 *
 *   wire   PWM pin (timer output)   taps v1 v2 v3     notes
 *   1      D11 (OC1A, PB5)          A0  A1  A2
 *   2      D12 (OC1B, PB6)          A3  A4  A5
 *   3      D13 (OC1C, PB7)          A8  A9  A10       only with SMARIG_N_WIRES 3;
 *                                                     D13 also drives the board LED
 *   laser displacement sensor  A6
 *   load-cell amplifier        A7
 *
 * Timers:
 *   Timer0  millis()/micros() of the Arduino core (untouched)
 *   Timer1  heater PWM: 8-bit phase-correct, prescaler 64 (490 Hz), outputs
 *           OC1A/OC1B/OC1C driven directly through the registers
 *   Timer5  sample clock: CTC on OCR5A, prescaler 64 (250 kHz counter),
 *           one compare interrupt per sample (10..100 Hz)
 *   Timer2, Timer3, Timer4  stopped (unused)
 *
 * Between ticks the CPU sleeps in SLEEP_MODE_IDLE; the UART receive interrupt,
 * the millis() interrupt and the sample clock wake it. The AVR hardware
 * watchdog (1 s) resets the board if the main loop ever hangs.
 *
 * Build: `make -C firmware/arduino_mega` (arduino-mk), or open this sketch in
 * the Arduino IDE (board "Arduino Mega or Mega 2560"). The Makefile enlarges
 * the serial buffers (-DSERIAL_TX_BUFFER_SIZE=256); with the IDE's default
 * 64-byte buffer a frame briefly blocks in Serial.write, which is harmless.
 */

#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <util/crc16.h>
#include <stdlib.h>
#include <string.h>

#ifndef SMARIG_N_WIRES
#define SMARIG_N_WIRES 2 /* compile-time setting: 1, 2 or 3 wires */
#endif
#if SMARIG_N_WIRES < 1 || SMARIG_N_WIRES > 3
#error "SMARIG_N_WIRES must be 1, 2 or 3"
#endif

#ifndef SMARIG_MAX_RATE_HZ
#define SMARIG_MAX_RATE_HZ 100 /* protocol v1 range is 10..100 Hz */
#endif

#define FW_NAME "smarig-fw"
#define FW_VERSION "1.0.0"
#define PROTOCOL_VERSION 1
#define BAUD 115200UL
#define PULSE_SETTLE_US 50
#define PULSE_US 1100      /* length of one wire's measurement pulse, µs (in the hello) */
#define CMD_MAX 64         /* host line limit without the line ending */
#define DEFAULT_RATE_HZ 20
#define DEFAULT_WATCHDOG_MS 300

#define FLAG_WATCHDOG 1
#define FLAG_PULSE 2
#define FLAG_BOOT 4
#define FLAG_CMD_ERROR 8
#define FLAG_OVERRUN 16

/* ---- pin map ------------------------------------------------------------ */

struct WirePins {
  volatile uint16_t *ocr;  /* 16-bit compare register (written high byte first) */
  uint8_t com_bit;         /* COM1x1 bit in TCCR1A (non-inverting PWM) */
  uint8_t port_bit;        /* bit in PORTB / DDRB */
  uint8_t taps[3];         /* analogRead channels of v1, v2, v3 */
};

static const WirePins WIRES[3] = {
  {&OCR1A, COM1A1, PB5, {0, 1, 2}},
  {&OCR1B, COM1B1, PB6, {3, 4, 5}},
  {&OCR1C, COM1C1, PB7, {8, 9, 10}},
};
#define DISP_CHANNEL 6
#define LOAD_CHANNEL 7

#if SMARIG_N_WIRES == 1
#define PINS_TEXT "pwm=11;taps=A0:A1:A2;disp=A6;load=A7"
#elif SMARIG_N_WIRES == 2
#define PINS_TEXT "pwm=11:12;taps=A0:A1:A2:A3:A4:A5;disp=A6;load=A7"
#else
#define PINS_TEXT "pwm=11:12:13;taps=A0:A1:A2:A3:A4:A5:A8:A9:A10;disp=A6;load=A7"
#endif

/* ---- state --------------------------------------------------------------- */

static uint8_t duty[SMARIG_N_WIRES];       /* commanded duties, 0..255 */
static uint16_t rate_hz = DEFAULT_RATE_HZ;
static uint16_t watchdog_ms = DEFAULT_WATCHDOG_MS;
static bool pulse_on = true;
static bool watchdog_tripped = false;
static bool cmd_error = false;           /* a command was rejected since the last frame */
static bool overrun = false;             /* a tick was missed or the TX queue was full */
static uint32_t last_cmd_ms = 0;         /* millis() of the last valid command */
static uint32_t seq = 0;

static volatile uint8_t ticks_pending = 0;
static volatile uint32_t tick_ms = 0;

static char cmd_buf[CMD_MAX + 2];
static uint8_t cmd_len = 0;
static bool cmd_discard = false;         /* inside an overlong line */

/* Clear the reset cause and stop a watchdog left running by a watchdog reset
 * before the C runtime starts (otherwise the board could loop in resets). */
void wdt_init(void) __attribute__((naked, used, section(".init3")));
void wdt_init(void) {
  MCUSR = 0;
  wdt_disable();
}

/* ---- outputs ------------------------------------------------------------- */

/* Drive wire k's MOSFET with a duty: 0 and 255 as plain levels, else PWM. */
static void apply_duty(uint8_t k) {
  const WirePins &w = WIRES[k];
  uint8_t d = duty[k];
  uint8_t s = SREG;
  cli();
  if (d == 0) {
    TCCR1A &= ~_BV(w.com_bit);
    PORTB &= ~_BV(w.port_bit);
  } else if (d == 255) {
    TCCR1A &= ~_BV(w.com_bit);
    PORTB |= _BV(w.port_bit);
  } else {
    *w.ocr = d;
    TCCR1A |= _BV(w.com_bit);
  }
  SREG = s;
}

/* Measurement pulse: MOSFET fully on, timer output disconnected. */
static void force_on(uint8_t k) {
  const WirePins &w = WIRES[k];
  uint8_t s = SREG;
  cli();
  TCCR1A &= ~_BV(w.com_bit);
  PORTB |= _BV(w.port_bit);
  SREG = s;
}

static void all_off(void) {
  for (uint8_t k = 0; k < SMARIG_N_WIRES; k++) {
    duty[k] = 0;
    apply_duty(k);
  }
}

/* The core's init() starts every timer in PWM mode; stop those this sketch
 * does not use (2, 3, 4) so they cannot drive a pin or cost interrupts. */
static void stop_unused_timers(void) {
  TCCR2B = 0;
  TCCR3B = 0;
  TCCR4B = 0;
}

static void setup_pwm(void) {
  for (uint8_t k = 0; k < SMARIG_N_WIRES; k++) {
    PORTB &= ~_BV(WIRES[k].port_bit);
    DDRB |= _BV(WIRES[k].port_bit);
  }
  /* 8-bit phase-correct PWM (WGM 1), prescaler 64: what analogWrite uses. */
  TCCR1A = _BV(WGM10);
  TCCR1B = _BV(CS11) | _BV(CS10);
  OCR1A = OCR1B = OCR1C = 0;
}

/* ---- sample clock -------------------------------------------------------- */

/* Change the sample period. The next tick comes one new period after the
 * previous tick, or at once if that moment has already passed. */
static void set_rate(uint16_t hz) {
  uint16_t top = (uint16_t)((F_CPU / 64UL + hz / 2) / hz - 1);
  uint8_t s = SREG;
  cli();
  rate_hz = hz;
  OCR5A = top;
  if (TCNT5 >= top) {
    TCNT5 = 0;
    if (ticks_pending < 255) ticks_pending++;
    tick_ms = millis();
  }
  SREG = s;
}

static void setup_sample_clock(void) {
  TCCR5A = 0;
  TCCR5B = _BV(WGM52) | _BV(CS51) | _BV(CS50); /* CTC on OCR5A, clk/64 */
  TCNT5 = 0;
  set_rate(DEFAULT_RATE_HZ);
  TIFR5 = _BV(OCF5A);
  TIMSK5 = _BV(OCIE5A);
}

ISR(TIMER5_COMPA_vect) {
  tick_ms = millis();
  if (ticks_pending < 255) ticks_pending++;
}

/* ---- line output --------------------------------------------------------- */

static const char HEX_DIGITS[] = "0123456789ABCDEF";

/* Append "*XXXX\r\n" to line (of length n) and queue it; returns its length. */
static uint8_t send_line(char *line, uint8_t n) {
  uint16_t crc = 0;
  for (uint8_t i = 0; i < n; i++) crc = _crc_xmodem_update(crc, (uint8_t)line[i]);
  line[n++] = '*';
  line[n++] = HEX_DIGITS[(crc >> 12) & 15];
  line[n++] = HEX_DIGITS[(crc >> 8) & 15];
  line[n++] = HEX_DIGITS[(crc >> 4) & 15];
  line[n++] = HEX_DIGITS[crc & 15];
  line[n++] = '\r';
  line[n++] = '\n';
  Serial.write((const uint8_t *)line, n);
  return n;
}

static uint8_t put_str(char *buf, uint8_t n, const char *s) {
  while (*s) buf[n++] = *s++;
  return n;
}

static uint8_t put_uint(char *buf, uint8_t n, uint32_t v) {
  char tmp[11];
  ultoa(v, tmp, 10);
  return put_str(buf, n, tmp);
}

static void send_error(const char *code, const char *detail) {
  char line[72];
  uint8_t n = put_str(line, 0, "E,");
  n = put_str(line, n, code);
  line[n++] = ',';
  n = put_str(line, n, detail);
  send_line(line, n);
  cmd_error = true;
}

static void send_ack(char letter, bool with_value, uint16_t value) {
  char line[24];
  uint8_t n = put_str(line, 0, "A,");
  line[n++] = letter;
  if (with_value) {
    line[n++] = ',';
    n = put_uint(line, n, value);
  }
  send_line(line, n);
}

static void send_hello(void) {
  char line[128];
  uint8_t n = put_str(line, 0, "H," FW_NAME "," FW_VERSION ",");
  n = put_uint(line, n, PROTOCOL_VERSION);
  line[n++] = ',';
  n = put_uint(line, n, SMARIG_N_WIRES);
  line[n++] = ',';
  n = put_uint(line, n, rate_hz);
  line[n++] = ',';
  n = put_uint(line, n, watchdog_ms);
  line[n++] = ',';
  line[n++] = pulse_on ? '1' : '0';
  line[n++] = ',';
  n = put_uint(line, n, PULSE_US);
  line[n++] = ',';
  n = put_str(line, n, PINS_TEXT);
  send_line(line, n);
}

/* ---- command parser ------------------------------------------------------ */

enum FieldResult { FIELD_OK, FIELD_SYNTAX, FIELD_RANGE };

/* Parse a decimal field [s, e) into *v, range lo..hi. */
static FieldResult parse_field(const char *s, const char *e, uint16_t lo, uint16_t hi,
                               uint16_t *v) {
  if (s == e) return FIELD_SYNTAX;
  uint32_t x = 0;
  for (const char *p = s; p < e; p++) {
    if (*p < '0' || *p > '9') return FIELD_SYNTAX;
    if (x < 100000UL) x = x * 10 + (uint8_t)(*p - '0');
  }
  if (x < lo || x > hi) return FIELD_RANGE;
  *v = (uint16_t)x;
  return FIELD_OK;
}

static int8_t hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1; /* the checksum is upper-case hex only */
}

/* Split the fields after the command letter; returns the count (max out_n + 1). */
static uint8_t split_fields(char *body, uint8_t len, const char **starts, const char **ends,
                            uint8_t out_n) {
  uint8_t count = 0;
  if (len <= 1) return 0;
  const char *p = body + 2; /* after "X," */
  const char *end = body + len;
  const char *s = p;
  for (;; p++) {
    if (p == end || *p == ',') {
      if (count < out_n) {
        starts[count] = s;
        ends[count] = p;
      }
      count++;
      if (p == end) break;
      s = p + 1;
    }
  }
  return count;
}

/* A single-value command: exactly one field in lo..hi. */
static bool one_value(const char *const *starts, const char *const *ends, uint8_t count,
                      uint16_t lo, uint16_t hi, uint16_t *v, const char *what) {
  if (count != 1) {
    send_error("SYNTAX", "expected one value");
    return false;
  }
  FieldResult r = parse_field(starts[0], ends[0], lo, hi, v);
  if (r == FIELD_SYNTAX) {
    send_error("SYNTAX", "not a number");
    return false;
  }
  if (r == FIELD_RANGE) {
    send_error("RANGE", what);
    return false;
  }
  return true;
}

static void handle_line(char *line, uint8_t len) {
  if (len > 0 && line[len - 1] == '\r') len--;
  if (len == 0) return; /* blank line: nothing to do, not an error */
  if (len > CMD_MAX) {
    send_error("LONG", "line over 64 bytes");
    return;
  }
  /* checksum: '*' and four hex digits at the end */
  if (len < 5 || line[len - 5] != '*') {
    send_error("CRC", "checksum missing");
    return;
  }
  uint16_t want = 0;
  for (uint8_t i = len - 4; i < len; i++) {
    int8_t h = hex_value(line[i]);
    if (h < 0) {
      send_error("CRC", "checksum not hex");
      return;
    }
    want = (want << 4) | (uint8_t)h;
  }
  uint8_t blen = len - 5;
  uint16_t crc = 0;
  for (uint8_t i = 0; i < blen; i++) crc = _crc_xmodem_update(crc, (uint8_t)line[i]);
  if (crc != want) {
    send_error("CRC", "checksum mismatch");
    return;
  }
  if (blen == 0) {
    send_error("UNKNOWN", "empty command");
    return;
  }
  char letter = line[0];
  if (strchr("DRWPSH", letter) == NULL || letter == '\0') {
    send_error("UNKNOWN", "unknown command letter");
    return;
  }
  if (blen > 1 && line[1] != ',') {
    send_error("UNKNOWN", "unknown command");
    return;
  }
  const char *starts[SMARIG_N_WIRES + 1];
  const char *ends[SMARIG_N_WIRES + 1];
  uint8_t count = split_fields(line, blen, starts, ends, SMARIG_N_WIRES + 1);
  uint16_t v = 0;

  switch (letter) {
    case 'D': {
      if (count == 0) {
        send_error("SYNTAX", "no duties");
        return;
      }
      /* syntax of every field first, then the count, then the range */
      uint16_t vals[SMARIG_N_WIRES];
      bool range_bad = false;
      const char *p = line + 2;
      const char *end = line + blen;
      for (uint8_t i = 0; i < count; i++) {
        const char *e = p;
        while (e < end && *e != ',') e++;
        uint16_t x = 0;
        FieldResult r = parse_field(p, e, 0, 255, &x);
        if (r == FIELD_SYNTAX) {
          send_error("SYNTAX", "duty is not a number");
          return;
        }
        if (r == FIELD_RANGE) range_bad = true;
        if (i < SMARIG_N_WIRES) vals[i] = x;
        p = e + 1;
      }
      if (count != SMARIG_N_WIRES) {
        send_error("COUNT", SMARIG_N_WIRES == 1 ? "expected 1 duty"
                            : SMARIG_N_WIRES == 2 ? "expected 2 duties" : "expected 3 duties");
        return;
      }
      if (range_bad) {
        send_error("RANGE", "duty outside 0..255");
        return;
      }
      for (uint8_t k = 0; k < SMARIG_N_WIRES; k++) {
        duty[k] = (uint8_t)vals[k];
        apply_duty(k);
      }
      watchdog_tripped = false;
      break;
    }
    case 'R':
      if (!one_value(starts, ends, count, 10, SMARIG_MAX_RATE_HZ, &v, "rate outside 10..100 Hz"))
        return;
      set_rate(v);
      send_ack('R', true, v);
      break;
    case 'W':
      if (!one_value(starts, ends, count, 50, 1000, &v, "watchdog outside 50..1000 ms")) return;
      watchdog_ms = v;
      send_ack('W', true, v);
      break;
    case 'P':
      if (!one_value(starts, ends, count, 0, 1, &v, "pulse must be 0 or 1")) return;
      pulse_on = v != 0;
      send_ack('P', true, v);
      break;
    case 'S':
      if (count != 0) {
        send_error("SYNTAX", "S takes no value");
        return;
      }
      all_off();
      send_ack('S', false, 0);
      break;
    case 'H':
      if (count != 0) {
        send_error("SYNTAX", "H takes no value");
        return;
      }
      send_hello();
      break;
  }
  last_cmd_ms = millis(); /* every valid command feeds the watchdog */
}

static void poll_serial(void) {
  while (Serial.available() > 0) {
    char c = (char)Serial.read();
    if (c == '\n') {
      if (cmd_discard) {
        send_error("LONG", "line over 64 bytes");
      } else {
        handle_line(cmd_buf, cmd_len);
      }
      cmd_len = 0;
      cmd_discard = false;
    } else if (cmd_discard) {
      /* drop the rest of an overlong line */
    } else if (cmd_len < CMD_MAX + 1) {
      cmd_buf[cmd_len++] = c; /* room for 64 bytes and a '\r' */
    } else {
      cmd_discard = true;
    }
  }
}

/* ---- sampling ------------------------------------------------------------ */

EMPTY_INTERRUPT(ADC_vect);

/* One conversion on channel ch (0..15) against AVCC, the CPU idle-sleeping
 * until it completes (less digital noise than analogRead's busy wait, same
 * 104 us at the core's ADC clock of 125 kHz). */
static uint16_t adc_read(uint8_t ch) {
  if (ch & 8) ADCSRB |= _BV(MUX5); else ADCSRB &= ~_BV(MUX5);
  ADMUX = _BV(REFS0) | (ch & 7);
  ADCSRA |= _BV(ADIE) | _BV(ADSC);
  while (ADCSRA & _BV(ADSC)) {
    cli();
    if (ADCSRA & _BV(ADSC)) {
      sleep_enable();
      sei();
      sleep_cpu();
      sleep_disable();
    }
    sei();
  }
  uint8_t lo = ADCL;
  uint8_t hi = ADCH;
  return ((uint16_t)hi << 8) | lo;
}

static void sample(uint32_t t_ms, uint8_t missed) {
  uint8_t flags = 0;
  if (missed) overrun = true;

  /* Host watchdog: zero every duty at the first tick past the timeout. */
  if (!watchdog_tripped && (int32_t)(t_ms - last_cmd_ms) >= (int32_t)watchdog_ms) {
    all_off();
    watchdog_tripped = true;
  }

  bool pulse = pulse_on;
  uint16_t taps[SMARIG_N_WIRES][3];
  for (uint8_t k = 0; k < SMARIG_N_WIRES; k++) {
    uint32_t t0 = micros();
    if (pulse) {
      force_on(k);
      delayMicroseconds(PULSE_SETTLE_US);
    }
    for (uint8_t j = 0; j < 3; j++) {
      uint16_t sum = 0;
      for (uint8_t r = 0; r < 3; r++) sum += adc_read(WIRES[k].taps[j]);
      taps[k][j] = (sum + 1) / 3; /* rounded mean of three conversions */
    }
    if (pulse) {
      /* hold the pulse to exactly PULSE_US (the readings take about 1.06 ms),
       * so the hello's pulse_us is the pulse's true length and its heat is known */
      while ((uint32_t)(micros() - t0) < PULSE_US) {
      }
      apply_duty(k);
    }
  }
  uint16_t disp = adc_read(DISP_CHANNEL);
  uint16_t load = adc_read(LOAD_CHANNEL);

  if (watchdog_tripped) flags |= FLAG_WATCHDOG;
  if (pulse) flags |= FLAG_PULSE;
  if (seq == 0) flags |= FLAG_BOOT;
  if (cmd_error) flags |= FLAG_CMD_ERROR;
  if (overrun) flags |= FLAG_OVERRUN;
  cmd_error = false;
  overrun = false;

  char line[128];
  uint8_t n = put_str(line, 0, "F,");
  /* OVERRUN for the next frame if the transmit queue cannot take this one
   * (at most a whole empty queue) without blocking: the link is behind */
  uint8_t room = (uint8_t)Serial.availableForWrite();
  n = put_uint(line, n, seq);
  line[n++] = ',';
  n = put_uint(line, n, t_ms);
  line[n++] = ',';
  n = put_uint(line, n, flags);
  for (uint8_t k = 0; k < SMARIG_N_WIRES; k++) {
    for (uint8_t j = 0; j < 3; j++) {
      line[n++] = ',';
      n = put_uint(line, n, taps[k][j]);
    }
  }
  line[n++] = ',';
  n = put_uint(line, n, disp);
  line[n++] = ',';
  n = put_uint(line, n, load);
  for (uint8_t k = 0; k < SMARIG_N_WIRES; k++) {
    line[n++] = ',';
    n = put_uint(line, n, duty[k]);
  }
  n = send_line(line, n);
  if (room < n && room < SERIAL_TX_BUFFER_SIZE - 1) overrun = true;
  seq++;
}

/* ---- main ---------------------------------------------------------------- */

void setup() {
  stop_unused_timers();
  setup_pwm();
  all_off();
  Serial.begin(BAUD);
  ADMUX = _BV(REFS0); /* AVCC, 5 V; the core's init() set the 125 kHz ADC clock and ADEN */
  set_sleep_mode(SLEEP_MODE_IDLE);
  last_cmd_ms = millis();
  setup_sample_clock();
  wdt_enable(WDTO_1S);
}

void loop() {
  wdt_reset();
  poll_serial();

  uint8_t n;
  uint32_t t;
  cli();
  n = ticks_pending;
  ticks_pending = 0;
  t = tick_ms;
  sei();
  if (n > 0) sample(t, n > 1);

  /* Sleep until the next interrupt unless work is already waiting. */
  cli();
  if (ticks_pending == 0 && Serial.available() == 0) {
    sleep_enable();
    sei();
    sleep_cpu();
    sleep_disable();
  }
  sei();
}
