/*
 * smarig firmware-in-the-loop harness: a thin C layer over libsimavr, driven
 * from Python through ctypes (smarig/sim/avr/_lib.py compiles it at run time).
 *
 * It runs an ATmega2560 ELF and
 *   - feeds ADC conversions (ADC0..ADC15; simavr 1.6 models only ADC0..7,
 *     so results of ADC8..15 are written over ADCL/ADCH when the firmware
 *     reads them) from per-channel voltage tables that Python fills
 *     from the plant model (two tables per tap channel: MOSFET off / on, each a
 *     ring of three noisy values, one per conversion); the table is chosen at
 *     conversion start from the wire's instantaneous MOSFET state;
 *   - stops and hands control back to Python when a conversion starts and the
 *     tables are older than `stale_cycles`, so Python can step the plant first;
 *   - integrates every wire's MOSFET on-time exactly, instruction by
 *     instruction, from the timer compare register, the timer output enable
 *     (COM bit) and the PORT/DDR bits;
 *   - queues UART0 bytes in both directions, injecting host bytes only while
 *     the receiver is enabled and its FIFO has room, and times bytes as
 *     10-bit 8N1 characters (simavr 1.6 counts 11 bits).
 * The AVR sleep callback is a no-op, so idle sleep costs no wall time.
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_io.h>
#include <simavr/avr_adc.h>
#include <simavr/avr_uart.h>

#define HX_WIRES 3
#define HX_CHANNELS 16
#define HX_RING 3
#define HX_TXQ (1u << 16)
#define HX_RXQ (1u << 14)

typedef struct {
	uint16_t tccra, ocr, port, ddr; /* data-space addresses */
	uint8_t com_bit, bit;
	uint8_t level;                  /* current mean level 0..255 */
	avr_cycle_count_t since;        /* cycle of the last level change */
	double acc;                     /* sum of level * cycles since the last take */
} hx_wire_t;

typedef struct {
	avr_t *avr;
	int n_wires;
	hx_wire_t w[HX_WIRES];
	int chan_wire[HX_CHANNELS];             /* wire owning a tap channel, -1 if none */
	uint16_t mv[HX_CHANNELS][2][HX_RING];   /* [channel][mosfet on][ring] millivolts */
	uint8_t ring[HX_CHANNELS];
	avr_cycle_count_t table_cycle, stale_cycles;
	int stop, pending_ch, pending_state;
	uint32_t conversions, conversions_on;
	avr_irq_t *adc_irq, *uart_irq;
	uint8_t txq[HX_TXQ];
	uint32_t tx_head, tx_tail;      /* head: next write; tail: next read */
	uint64_t tx_total;
	uint8_t tx_last;
	uint8_t rxq[HX_RXQ];
	uint32_t rx_head, rx_tail;
	int rx_full;
	uint16_t ucsrb;                 /* UCSR0B, for the RXEN0 bit */
	avr_uart_t *uart;               /* UART0's simavr state */
	avr_io_read_t adcl_read;        /* simavr's ADCL read handler, wrapped */
	void *adcl_param;
	int hi_pending;                 /* a conversion of ADC8..15 awaits its ADCL read */
	uint16_t hi_count;              /* ... and its result, 0..1023 */
	uint32_t uart_cpb_set;          /* cycles per byte we last set */
} hx_t;

/* Only errors reach stderr; simavr's info and debug chatter is dropped. */
static void hx_logger(avr_t *avr, const int level, const char *format, va_list ap)
{
	(void)avr;
	if (level <= LOG_ERROR)
		vfprintf(stderr, format, ap);
}

static void hx_sleep_noop(avr_t *avr, avr_cycle_count_t how_long)
{
	(void)avr;
	(void)how_long;
}

static inline uint8_t hx_level(hx_t *h, hx_wire_t *w)
{
	uint8_t *d = h->avr->data;
	if (d[w->tccra] & (1u << w->com_bit))
		return d[w->ocr];
	uint8_t m = (uint8_t)(1u << w->bit);
	return ((d[w->port] & m) && (d[w->ddr] & m)) ? 255 : 0;
}

/* Instantaneous MOSFET state: forced levels as they are; with the timer output
 * connected, the 8-bit phase-correct waveform at clk/64 (period 510 counts),
 * high while the counter is below the compare value. */
static int hx_on_now(hx_t *h, hx_wire_t *w)
{
	uint8_t *d = h->avr->data;
	if (d[w->tccra] & (1u << w->com_bit)) {
		uint32_t t = (uint32_t)((h->avr->cycle / 64) % 510);
		uint32_t tcnt = t <= 255 ? t : 510 - t;
		return tcnt < d[w->ocr];
	}
	return hx_level(h, w) == 255;
}

static void hx_update_levels(hx_t *h)
{
	avr_cycle_count_t now = h->avr->cycle;
	for (int k = 0; k < h->n_wires; k++) {
		hx_wire_t *w = &h->w[k];
		uint8_t l = hx_level(h, w);
		if (l != w->level) {
			w->acc += (double)w->level * (double)(now - w->since);
			w->level = l;
			w->since = now;
		}
	}
}

static void hx_feed_channel(hx_t *h, int ch, int state)
{
	uint8_t i = h->ring[ch];
	h->ring[ch] = (uint8_t)((i + 1) % HX_RING);
	uint16_t mv = h->mv[ch][state][i];
	if (ch < 8) {
		h->hi_pending = 0;
		avr_raise_irq(h->adc_irq + ADC_IRQ_ADC0 + ch, mv);
	} else {
		/* simavr 1.6 keeps values for ADC0..7 only; ADC8..15 results are
		 * written over the data registers when the firmware reads ADCL */
		uint32_t c = (uint32_t)mv * 1023u / 5000u;
		h->hi_count = (uint16_t)(c > 1023 ? 1023 : c);
		h->hi_pending = 1;
	}
}

#define HX_ADCL 0x78
#define HX_ADCH 0x79

/* Wraps simavr's ADCL read: simavr computes the result, then a pending
 * ADC8..15 result replaces it (right-adjusted, as the firmware reads it). */
static uint8_t hx_adcl_read(struct avr_t *avr, avr_io_addr_t addr, void *param)
{
	hx_t *h = (hx_t *)param;
	uint8_t v = h->adcl_read(avr, addr, h->adcl_param);
	if (h->hi_pending) {
		h->hi_pending = 0;
		avr->data[HX_ADCL] = (uint8_t)h->hi_count;
		avr->data[HX_ADCH] = (uint8_t)(h->hi_count >> 8);
		v = avr->data[HX_ADCL];
	}
	return v;
}

static void hx_adc_trigger(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq;
	hx_t *h = (hx_t *)param;
	union {
		avr_adc_mux_t mux;
		uint32_t v;
	} e = { .v = value };
	if (e.mux.kind != ADC_MUX_SINGLE || e.mux.src >= HX_CHANNELS)
		return;
	int ch = e.mux.src;
	int wk = h->chan_wire[ch];
	int state = wk >= 0 ? hx_on_now(h, &h->w[wk]) : 0;
	h->conversions++;
	if (state)
		h->conversions_on++;
	if (h->avr->cycle - h->table_cycle > h->stale_cycles) {
		h->pending_ch = ch;
		h->pending_state = state;
		h->stop = 1;
		return;
	}
	hx_feed_channel(h, ch, state);
}

static void hx_uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq;
	hx_t *h = (hx_t *)param;
	uint32_t next = (h->tx_head + 1) % HX_TXQ;
	if (next == h->tx_tail) /* full: drop the oldest byte */
		h->tx_tail = (h->tx_tail + 1) % HX_TXQ;
	h->txq[h->tx_head] = (uint8_t)value;
	h->tx_head = next;
	h->tx_total++;
	h->tx_last = (uint8_t)value;
}

static void hx_uart_xoff(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq;
	((hx_t *)param)->rx_full = value ? 1 : 0;
}

static void hx_uart_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq;
	if (value)
		((hx_t *)param)->rx_full = 0;
}

hx_t *hx_new(const char *elf_path, uint32_t frequency, char *err, int errlen)
{
	elf_firmware_t f;
	memset(&f, 0, sizeof(f));
	avr_global_logger_set(hx_logger);
	if (elf_read_firmware(elf_path, &f) != 0) {
		snprintf(err, errlen, "cannot read ELF firmware %s", elf_path);
		return NULL;
	}
	avr_t *avr = avr_make_mcu_by_name("atmega2560");
	if (!avr) {
		snprintf(err, errlen, "libsimavr has no atmega2560 core");
		return NULL;
	}
	avr_init(avr);
	f.frequency = frequency;
	f.vcc = f.avcc = f.aref = 5000;
	avr_load_firmware(avr, &f);
	avr->frequency = frequency;
	avr->vcc = avr->avcc = avr->aref = 5000;
	avr->sleep = hx_sleep_noop;
	avr->log = LOG_ERROR;

	hx_t *h = calloc(1, sizeof(hx_t));
	if (!h) {
		snprintf(err, errlen, "out of memory");
		return NULL;
	}
	h->avr = avr;
	for (int c = 0; c < HX_CHANNELS; c++)
		h->chan_wire[c] = -1;
	h->stale_cycles = frequency / 1000; /* 1 ms */
	h->pending_ch = -1;
	h->ucsrb = 0xC1;

	h->adc_irq = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, 0);
	h->uart_irq = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), 0);
	if (!h->adc_irq || !h->uart_irq) {
		snprintf(err, errlen, "libsimavr atmega2560 core lacks ADC or UART0 IRQs");
		free(h);
		return NULL;
	}
	avr_irq_register_notify(h->adc_irq + ADC_IRQ_OUT_TRIGGER, hx_adc_trigger, h);
	avr_irq_register_notify(h->uart_irq + UART_IRQ_OUTPUT, hx_uart_out, h);
	avr_irq_register_notify(h->uart_irq + UART_IRQ_OUT_XOFF, hx_uart_xoff, h);
	avr_irq_register_notify(h->uart_irq + UART_IRQ_OUT_XON, hx_uart_xon, h);
	avr_io_addr_t a = AVR_DATA_TO_IO(HX_ADCL);
	h->adcl_read = avr->io[a].r.c;
	h->adcl_param = avr->io[a].r.param;
	if (h->adcl_read) {
		avr->io[a].r.c = hx_adcl_read;
		avr->io[a].r.param = h;
	}
	for (avr_io_t *io = avr->io_port; io; io = io->next) {
		if (io->kind && strcmp(io->kind, "uart") == 0 && ((avr_uart_t *)io)->name == '0')
			h->uart = (avr_uart_t *)io;
	}
	uint32_t flags = 0;
	avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
	flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
	avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
	return h;
}

void hx_free(hx_t *h)
{
	if (!h)
		return;
	avr_terminate(h->avr);
	free(h);
}

int hx_config_wire(hx_t *h, int k, uint16_t tccra, uint8_t com_bit, uint16_t ocr,
		uint16_t port, uint16_t ddr, uint8_t bit, int ch1, int ch2, int ch3)
{
	if (k < 0 || k >= HX_WIRES)
		return -1;
	hx_wire_t *w = &h->w[k];
	w->tccra = tccra;
	w->com_bit = com_bit;
	w->ocr = ocr;
	w->port = port;
	w->ddr = ddr;
	w->bit = bit;
	w->level = 0;
	w->since = h->avr->cycle;
	w->acc = 0;
	int chs[3] = { ch1, ch2, ch3 };
	for (int j = 0; j < 3; j++)
		if (chs[j] >= 0 && chs[j] < HX_CHANNELS)
			h->chan_wire[chs[j]] = k;
	if (k + 1 > h->n_wires)
		h->n_wires = k + 1;
	return 0;
}

void hx_set_stale_cycles(hx_t *h, uint64_t cycles)
{
	h->stale_cycles = cycles;
}

/* table: HX_CHANNELS * 2 * HX_RING millivolts, [channel][mosfet on][ring]. */
void hx_set_tables(hx_t *h, const uint16_t *table)
{
	memcpy(h->mv, table, sizeof(h->mv));
	memset(h->ring, 0, sizeof(h->ring));
	h->table_cycle = h->avr->cycle;
}

/* Feed the conversion that stopped the run (after hx_set_tables). Returns its
 * channel, or -1 if none was pending. */
int hx_resolve_pending(hx_t *h)
{
	int ch = h->pending_ch;
	if (ch < 0)
		return -1;
	hx_feed_channel(h, ch, h->pending_state);
	h->pending_ch = -1;
	return ch;
}

/* Run up to `cycles` more cycles. Returns 0 when the budget is used, 1 when a
 * conversion started on stale tables, 2 when the device has sent `tx_stop`
 * bytes in total (0: never) and its last byte ended a line, -1 when the core
 * stopped or crashed. */
/* simavr 1.6 times every UART byte as 11 bits (it always counts a parity
 * bit); the firmware uses 8N1, 10 bits. Correct it whenever the baud rate
 * registers were (re)written. */
static inline void hx_fix_uart_timing(hx_t *h)
{
	avr_uart_t *u = h->uart;
	if (u && u->cycles_per_byte != h->uart_cpb_set && u->cycles_per_byte % 11 == 0) {
		u->cycles_per_byte = u->cycles_per_byte / 11 * 10;
		h->uart_cpb_set = u->cycles_per_byte;
	}
}

int hx_run(hx_t *h, uint64_t cycles, uint64_t tx_stop)
{
	avr_t *avr = h->avr;
	avr_cycle_count_t end = avr->cycle + cycles;
	h->stop = 0;
	while (avr->cycle < end) {
		hx_fix_uart_timing(h);
		while (h->rx_tail != h->rx_head && !h->rx_full &&
				(avr->data[h->ucsrb] & (1u << 4))) { /* RXEN0 */
			uint8_t b = h->rxq[h->rx_tail];
			h->rx_tail = (h->rx_tail + 1) % HX_RXQ;
			avr_raise_irq(h->uart_irq + UART_IRQ_INPUT, b);
		}
		int st = avr_run(avr);
		if (st == cpu_Done || st == cpu_Crashed)
			return -1;
		hx_update_levels(h);
		if (h->stop)
			return 1;
		if (tx_stop && h->tx_total >= tx_stop && h->tx_last == '\n')
			return 2;
	}
	return 0;
}

/* Board reset (as the DTR pulse of a Mega's USB link does). */
void hx_reset(hx_t *h)
{
	avr_reset(h->avr);
	h->avr->sleep = hx_sleep_noop;
	h->rx_full = 0;
}

uint64_t hx_cycle(hx_t *h)
{
	return h->avr->cycle;
}

/* Per wire MOSFET on-cycles since the previous take (sum of level/255 * cycles). */
void hx_take_on_cycles(hx_t *h, double *out)
{
	avr_cycle_count_t now = h->avr->cycle;
	for (int k = 0; k < h->n_wires; k++) {
		hx_wire_t *w = &h->w[k];
		w->acc += (double)w->level * (double)(now - w->since);
		w->since = now;
		out[k] = w->acc / 255.0;
		w->acc = 0;
	}
}

int hx_level_now(hx_t *h, int k)
{
	return (k >= 0 && k < h->n_wires) ? hx_level(h, &h->w[k]) : -1;
}

/* Overwrite one program word (byte address, little-endian), e.g. to plant a
 * hang for a watchdog test. Returns the previous word, or -1 out of range. */
int32_t hx_poke_flash(hx_t *h, uint32_t addr, uint16_t word)
{
	if (addr + 1 > h->avr->flashend)
		return -1;
	int32_t old = h->avr->flash[addr] | (h->avr->flash[addr + 1] << 8);
	h->avr->flash[addr] = (uint8_t)word;
	h->avr->flash[addr + 1] = (uint8_t)(word >> 8);
	return old;
}

uint8_t hx_peek(hx_t *h, uint16_t addr)
{
	return h->avr->data[addr];
}

void hx_counters(hx_t *h, uint32_t *out)
{
	out[0] = h->conversions;
	out[1] = h->conversions_on;
}

int hx_uart_write(hx_t *h, const uint8_t *buf, int n)
{
	int i;
	for (i = 0; i < n; i++) {
		uint32_t next = (h->rx_head + 1) % HX_RXQ;
		if (next == h->rx_tail)
			break;
		h->rxq[h->rx_head] = buf[i];
		h->rx_head = next;
	}
	return i;
}

int hx_uart_pending_in(hx_t *h)
{
	return (int)((h->rx_head + HX_RXQ - h->rx_tail) % HX_RXQ);
}

int hx_uart_available(hx_t *h)
{
	return (int)((h->tx_head + HX_TXQ - h->tx_tail) % HX_TXQ);
}

int hx_uart_read(hx_t *h, uint8_t *buf, int n)
{
	int i = 0;
	while (i < n && h->tx_tail != h->tx_head) {
		buf[i++] = h->txq[h->tx_tail];
		h->tx_tail = (h->tx_tail + 1) % HX_TXQ;
	}
	return i;
}

uint64_t hx_tx_total(hx_t *h)
{
	return h->tx_total;
}
