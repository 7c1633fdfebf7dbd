/*
 * The uArm Swift Pro's board around the maker's firmware image, on simavr's emulated ATmega2560.
 *
 * What the firmware sees of the board, at pin level (docs/board.md has the facts and where in each
 * firmware's source they were read): UART0 bytes in and out; the three AS5600 angle sensors, each
 * answering on its bit-banged I2C bus with the count it is given; the steppers' STEP pulses counted
 * with their DIR level into signed steps, and their EN levels; every input pin held at a level
 * (power on A5 and the other analog inputs in millivolts). Nothing here knows the arm's physics:
 * swiftpro_ros/sim/board.py drives this library (ctypes), turns the steps into the simulated body's
 * motion and the body's angles into the sensors' counts.
 *
 * Written against simavr 1.6 (Debian's libsimavr-dev). Built by `make` as a shared library.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_hex.h>
#include <simavr/sim_io.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_uart.h>
#include <simavr/avr_adc.h>
#include <simavr/avr_eeprom.h>

#define PORTS 11                     /* A..L without I */
#define INPUT_BYTES 4096
#define OUTPUT_BYTES 65536

/* ATmega2560 data-space address of PINx; DDRx is the next byte, PORTx the one after. */
static const uint16_t PIN_ADDRESS[PORTS] = {0x20, 0x23, 0x26, 0x29, 0x2C, 0x2F, 0x32, 0x100, 0x103, 0x106, 0x109};
static const char PORT_NAMES[PORTS + 1] = "ABCDEFGHJKL";

static int port_index(char name) {
    const char *at = strchr(PORT_NAMES, name);
    return at && *at ? (int)(at - PORT_NAMES) : -1;
}

enum bus_state { BUS_IDLE, BUS_RECEIVE, BUS_ACK_OUT, BUS_SEND, BUS_ACK_IN, BUS_IGNORE };

/* One AS5600 on its bus: a slave that answers reads of its registers (one byte a transaction). */
typedef struct sensor_bus {
    int sda_port, sda_bit, scl_port, scl_bit;
    int scl;           /* the clock's level as last seen */
    int master_sda;    /* what the master drives (1 when it releases the line: the pull-up) */
    int slave_low;     /* the sensor pulls the line low */
    enum bus_state state;
    int address_phase; /* the byte being received is the address */
    int reading;
    int bits;
    uint8_t shift, reg, out;
    uint16_t count;    /* the 12-bit angle the sensor reads */
    uint8_t status;    /* register 0x0B */
    uint32_t transactions;
} sensor_bus;

typedef struct stepper {
    int step_port, step_bit, dir_port, dir_bit, enable_port, enable_bit;
    int32_t steps;
} stepper;

struct board;
typedef struct port_hook {
    struct board *board;
    int port;
} port_hook;

typedef struct board {
    avr_t *avr;
    port_hook hooks[PORTS];
    uint8_t external[PORTS];  /* what the board drives on each input pin */
    uint8_t last_port[PORTS];
    uint32_t port_writes[PORTS];  /* PORTx changes seen (for finding where a firmware waits) */
    uint8_t tccr0b;  /* Timer0's clock select as last written */
    uint8_t tccr1b;  /* TCCR1B as the firmware last wrote it */
    uint64_t servo_rose_at;  /* the cycle the wrist servo's line (PH3) last went high */
    uint32_t servo_pulse_cycles;  /* the last software pulse's length on it (3.2.0's Servo ISR) */
    uint16_t upper_adc_mv[8];  /* A8..A15, which simavr 1.6 does not hold (its adc_values has 8) */
    avr_io_read_t adcl_reader;  /* simavr's own ADCL handler, for A0..A7 */
    void *adcl_param;
    int timer1_parked;  /* Timer1's clock held stopped in simavr while nothing can see it run */
    int in_tccr1b;  /* giving the timer's own TCCR1B handler a value of ours */
    int timsk1_stored_by_us;  /* no handler of simavr's keeps TIMSK1: ours stores it */
    sensor_bus sensors[3];    /* base, lower arm (left), upper arm (right) */
    stepper steppers[3];
    avr_irq_t *uart_input;
    int uart_xon;
    uint8_t input[INPUT_BYTES];
    int input_head, input_count;
    uint8_t output[OUTPUT_BYTES];
    int output_count;
    uint64_t output_lost;
} board;

static uint8_t reg_at(board *b, int port, int offset) {
    return b->avr->data[PIN_ADDRESS[port] + offset];
}

/* What the board drives on port p's input pins: its set levels, and the sensors pulling their data
 * lines low. simavr reads a pin set as input from the port's "external" value (where the firmware
 * turned its pull-up on, too), so that is kept up to date, and the pins' levels raised at once. */
static void apply_inputs(board *b, int p) {
    uint8_t value = b->external[p];
    for (int s = 0; s < 3; s++)
        if (b->sensors[s].sda_port == p && b->sensors[s].slave_low)
            value &= (uint8_t)~(1u << b->sensors[s].sda_bit);
    avr_ioport_external_t external = {.name = (unsigned long)PORT_NAMES[p], .mask = 0xFF, .value = value};
    avr_ioctl(b->avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(PORT_NAMES[p]), &external);
    uint8_t ddr = reg_at(b, p, 1);
    for (int bit = 0; bit < 8; bit++)
        if (!((ddr >> bit) & 1))
            avr_raise_irq(avr_io_getirq(b->avr, AVR_IOCTL_IOPORT_GETIRQ(PORT_NAMES[p]), bit), (value >> bit) & 1);
    /* The pins' IRQs pass only changes: after a reset cleared the PIN register a level the IRQ
     * already had would never reach it. So the register is set too (an output's bits do not count). */
    b->avr->data[PIN_ADDRESS[p]] = (uint8_t)((b->avr->data[PIN_ADDRESS[p]] & ddr) | (value & ~ddr));
}

static uint8_t register_value(sensor_bus *s, uint8_t reg) {
    switch (reg) {
    case 0x0B: return s->status;
    case 0x0C: case 0x0E: return (uint8_t)((s->count >> 8) & 0x0F);
    case 0x0D: case 0x0F: return (uint8_t)(s->count & 0xFF);
    default: return 0;
    }
}

/* The next register's byte on the line, its most significant bit first. */
static void send_next_byte(sensor_bus *s) {
    s->out = register_value(s, s->reg++);
    s->bits = 7;
    s->slave_low = !((s->out >> 7) & 1);
    s->state = BUS_SEND;
}

static void sensor_clock(sensor_bus *s, int rising) {
    if (rising) {
        if (s->state == BUS_RECEIVE) {
            s->shift = (uint8_t)((s->shift << 1) | (s->master_sda & 1));
            s->bits++;
        } else if (s->state == BUS_ACK_IN) {
            s->reading = s->master_sda == 0;  /* the master's ACK asks for another byte */
        }
        return;
    }
    switch (s->state) {  /* falling edge: the slave changes the line only while the clock is low */
    case BUS_RECEIVE:
        if (s->bits < 8)
            break;
        if (s->address_phase) {
            s->address_phase = 0;
            if ((s->shift >> 1) != 0x36) {
                s->state = BUS_IGNORE;
                break;
            }
            s->reading = s->shift & 1;
            s->transactions++;
        } else {
            s->reg = s->shift;  /* a register pointer (further bytes would be writes: acknowledged) */
        }
        s->slave_low = 1;
        s->state = BUS_ACK_OUT;
        break;
    case BUS_ACK_OUT:
        s->slave_low = 0;
        if (s->reading) {
            send_next_byte(s);
        } else {
            s->bits = 0;
            s->shift = 0;
            s->state = BUS_RECEIVE;
        }
        break;
    case BUS_SEND:
        if (--s->bits >= 0) {
            s->slave_low = !((s->out >> s->bits) & 1);
        } else {
            s->slave_low = 0;
            s->state = BUS_ACK_IN;
        }
        break;
    case BUS_ACK_IN:
        if (s->reading) {
            send_next_byte(s);
        } else {
            s->state = BUS_IGNORE;
        }
        break;
    default:
        break;
    }
}

/* The master changed SDA while the clock is high: a START (falling) or a STOP (rising). */
static void sensor_data(sensor_bus *s, int level) {
    if (s->scl) {
        if (level == 0) {
            s->state = BUS_RECEIVE;
            s->address_phase = 1;
            s->bits = 0;
            s->shift = 0;
        } else {
            s->state = BUS_IDLE;
        }
        s->slave_low = 0;
    }
    s->master_sda = level;
}

#define SERVO_PORT 7  /* H: the wrist servo's signal on PH3 (D6) */
#define SERVO_BIT 3

/* A write to a PORT or DDR register (``port`` and ``ddr`` their new values): the sensor buses'
 * edges, the steppers' pulses. */
static void port_changed(board *b, int p, uint8_t port, uint8_t ddr) {
    b->port_writes[p]++;
    for (int i = 0; i < 3; i++) {
        sensor_bus *s = &b->sensors[i];
        int pulled = s->slave_low;
        if (s->sda_port == p) {
            int driven = (ddr >> s->sda_bit) & 1;
            int level = driven ? (port >> s->sda_bit) & 1 : 1;
            if (level != s->master_sda)
                sensor_data(s, level);
        }
        if (s->scl_port == p) {
            int level = (port >> s->scl_bit) & 1;
            if (level != s->scl) {
                s->scl = level;
                sensor_clock(s, level);
            }
        }
        if (s->slave_low != pulled)
            apply_inputs(b, s->sda_port);
    }
    uint8_t rose = (uint8_t)(port & ~b->last_port[p]);
    uint8_t fell = (uint8_t)(~port & b->last_port[p]);
    if (p == SERVO_PORT && ((ddr >> SERVO_BIT) & 1)) {
        if ((rose >> SERVO_BIT) & 1)
            b->servo_rose_at = b->avr->cycle;
        else if (((fell >> SERVO_BIT) & 1) && b->servo_rose_at)
            b->servo_pulse_cycles = (uint32_t)(b->avr->cycle - b->servo_rose_at);
    }
    for (int i = 0; i < 3; i++) {
        stepper *m = &b->steppers[i];
        if (m->step_port == p && ((rose >> m->step_bit) & 1))
            m->steps += ((reg_at(b, m->dir_port, 2) >> m->dir_bit) & 1) ? 1 : -1;
    }
    b->last_port[p] = port;
}

/* PORTx written: the register holds the new value already. */
static void on_port(struct avr_irq_t *irq, uint32_t value, void *param) {
    port_hook *hook = (port_hook *)param;
    (void)irq;
    port_changed(hook->board, hook->port, (uint8_t)value, reg_at(hook->board, hook->port, 1));
}

/* DDRx written: raised before the register takes the new value. */
static void on_direction(struct avr_irq_t *irq, uint32_t value, void *param) {
    port_hook *hook = (port_hook *)param;
    (void)irq;
    port_changed(hook->board, hook->port, reg_at(hook->board, hook->port, 2), (uint8_t)value);
}

static void on_uart_output(struct avr_irq_t *irq, uint32_t value, void *param) {
    board *b = (board *)param;
    (void)irq;
    if (b->output_count < OUTPUT_BYTES)
        b->output[b->output_count++] = (uint8_t)value;
    else
        b->output_lost++;
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)value;
    ((board *)param)->uart_xon = 1;
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)value;
    ((board *)param)->uart_xon = 0;
}

#define TCCR0B_ADDRESS 0x45
#define MCUSR_ADDRESS 0x54  /* MCUSR, I/O 0x34 */
#define MCUSR_PORF 0x01
#define MCUSR_EXTRF 0x02
#define TCNT0_ADDRESS 0x46

/* Timer0 started from stopped: give it the count the firmware wrote while it was stopped. 4.x's
 * Grbl ends each step pulse with Timer0 (TCNT0 preset, then its clock started): on the chip the
 * pulse lasts 8 us, but simavr 1.6 drops a TCNT write while the timer has no clock, the timer then
 * runs a full 256 counts (128 us), and at the motors' top rates the pulses merged into one. */
static void on_tccr0b(struct avr_t *avr, avr_io_addr_t addr, uint8_t value, void *param) {
    board *b = (board *)param;
    (void)addr;
    int started = (b->tccr0b & 7) == 0 && (value & 7) != 0;
    b->tccr0b = value;
    if (started) {
        avr_io_addr_t io = AVR_DATA_TO_IO(TCNT0_ADDRESS);
        if (avr->io[io].w.c)
            avr->io[io].w.c(avr, TCNT0_ADDRESS, avr->data[TCNT0_ADDRESS], avr->io[io].w.param);
    }
}

#define TIMSK1_ADDRESS 0x6F
#define TCCR1B_ADDRESS 0x81
#define TIMSK1_OCIE1A 0x02
#define TIMER1_COMPA_VECTOR 17  /* ATmega2560 */

/* Timer1 with its compare interrupt off: on the chip it runs unseen, but 4.x's Grbl leaves it
 * there counting at full clock in CTC mode with OCR1A 1 (st_go_idle), which costs simavr an
 * event every two cycles (the 4.10.0 board at rest ran at 0.6x real time). Nothing reads its
 * count, so its clock is held stopped in simavr meanwhile (TCCR1B still reads what was written),
 * and started again when the interrupt is enabled, with the compare flag the chip would have
 * raised meanwhile, so the interrupt comes at once as on the chip. */
static void give_timer1_clock(board *b, uint8_t value, uint8_t taken) {
    avr_t *avr = b->avr;
    avr_io_addr_t io = AVR_DATA_TO_IO(TCCR1B_ADDRESS);
    b->in_tccr1b = 1;
    /* simavr's timer reconfigures only when the register's bits change: it must see what it took last */
    avr->data[TCCR1B_ADDRESS] = taken;
    avr->io[io].w.c(avr, TCCR1B_ADDRESS, value, avr->io[io].w.param);
    b->in_tccr1b = 0;
    avr->data[TCCR1B_ADDRESS] = b->tccr1b;
}

static void update_timer1(board *b) {
    avr_t *avr = b->avr;
    int enabled = avr->data[TIMSK1_ADDRESS] & TIMSK1_OCIE1A;
    int park = !enabled && (b->tccr1b & 7) != 0;
    if (park && !b->timer1_parked) {
        give_timer1_clock(b, b->tccr1b & ~7, b->tccr1b);
        b->timer1_parked = 1;
    } else if (!park && b->timer1_parked) {
        b->timer1_parked = 0;
        give_timer1_clock(b, b->tccr1b, b->tccr1b & ~7);
        if (enabled)
            for (int i = 0; i < avr->interrupts.vector_count; i++)
                if (avr->interrupts.vector[i]->vector == TIMER1_COMPA_VECTOR)
                    avr_raise_interrupt(avr, avr->interrupts.vector[i]);
    }
}

/* TCCR1B written: after the timer's own handler, which took the value (and runs the clock). */
static void on_tccr1b(struct avr_t *avr, avr_io_addr_t addr, uint8_t value, void *param) {
    board *b = (board *)param;
    (void)avr; (void)addr;
    if (b->in_tccr1b)
        return;
    b->tccr1b = value;
    b->timer1_parked = 0;
    update_timer1(b);
}

static void on_timsk1(struct avr_t *avr, avr_io_addr_t addr, uint8_t value, void *param) {
    board *b = (board *)param;
    if (b->timsk1_stored_by_us)
        avr->data[addr] = value;
    update_timer1(b);
}

#define ADCL_ADDRESS 0x78
#define ADCH_ADDRESS 0x79
#define ADCSRB_ADDRESS 0x7B
#define ADMUX_ADDRESS 0x7C
#define ADCSRB_MUX5 0x08

/* ADCL read: the conversion's result. simavr 1.6 holds values for A0..A7 only and reads 0 on
 * A8..A15 (MUX5 set), where the board has the pump's current sense (A9): those are the board's,
 * single-ended against AVcc (5 V) as both firmwares select, ADC = Vin * 1024 / Vref. */
static uint8_t on_adcl(struct avr_t *avr, avr_io_addr_t addr, void *param) {
    board *b = (board *)param;
    uint8_t low = b->adcl_reader(avr, addr, b->adcl_param);
    uint8_t mux = avr->data[ADMUX_ADDRESS] & 0x1F;
    if ((avr->data[ADCSRB_ADDRESS] & ADCSRB_MUX5) && mux < 8) {
        uint32_t counts = (uint32_t)b->upper_adc_mv[mux] * 1024u / 5000u;
        if (counts > 1023)
            counts = 1023;
        avr->data[ADCL_ADDRESS] = (uint8_t)(counts & 0xFF);
        avr->data[ADCH_ADDRESS] = (uint8_t)(counts >> 8);
        low = avr->data[ADCL_ADDRESS];
    }
    return low;
}

#define ADCSRA_ADDRESS 0x7A
#define ADCSRA_ADIF 0x10

/* ADCSRA written (after simavr's ADC took it): a 1 written to ADIF clears the flag on the chip;
 * simavr 1.6 stores it as set, so a firmware that clears it and starts a conversion in one write
 * (4.x's get_pump_adc, polling ADIF) saw the conversion done before it began. */
static void on_adcsra(struct avr_t *avr, avr_io_addr_t addr, uint8_t value, void *param) {
    (void)param;
    if (value & ADCSRA_ADIF)
        avr->data[addr] &= (uint8_t)~ADCSRA_ADIF;
}

static void no_sleep(avr_t *avr, avr_cycle_count_t how_long) {
    (void)avr; (void)how_long;  /* the caller paces the board against the wall clock */
}

static void preset(board *b, uint8_t reset_cause);

static int load_image(avr_t *avr, const char *path, char *error, int error_size) {
    elf_firmware_t firmware;
    memset(&firmware, 0, sizeof firmware);
    size_t n = strlen(path);
    if (n > 4 && strcmp(path + n - 4, ".hex") == 0) {
        ihex_chunk_p chunks = NULL;
        int count = read_ihex_chunks(path, &chunks);
        if (count <= 0) {
            snprintf(error, error_size, "cannot read the Intel hex image %s", path);
            return -1;
        }
        uint32_t end = 0;
        for (int i = 0; i < count; i++)
            if (chunks[i].baseaddr < 0x40000 && chunks[i].baseaddr + chunks[i].size > end)
                end = chunks[i].baseaddr + chunks[i].size;
        firmware.flash = calloc(1, end);
        for (int i = 0; i < count; i++)
            if (chunks[i].baseaddr < 0x40000)
                memcpy(firmware.flash + chunks[i].baseaddr, chunks[i].data, chunks[i].size);
        firmware.flashsize = end;
        free_ihex_chunks(chunks);
    } else if (elf_read_firmware(path, &firmware) != 0) {
        snprintf(error, error_size, "cannot read the ELF image %s", path);
        return -1;
    }
    avr_load_firmware(avr, &firmware);
    return 0;
}

static void bus(sensor_bus *s, char sda_port, int sda_bit, char scl_port, int scl_bit) {
    memset(s, 0, sizeof *s);
    s->sda_port = port_index(sda_port);
    s->sda_bit = sda_bit;
    s->scl_port = port_index(scl_port);
    s->scl_bit = scl_bit;
    s->master_sda = 1;
    s->count = 2048;
    s->status = 0x20;  /* MD: magnet detected; neither too weak (ML) nor too strong (MH) */
}

static void motor(stepper *m, char step_port, int step_bit, char dir_port, int dir_bit, char enable_port,
                  int enable_bit) {
    m->step_port = port_index(step_port);
    m->step_bit = step_bit;
    m->dir_port = port_index(dir_port);
    m->dir_bit = dir_bit;
    m->enable_port = port_index(enable_port);
    m->enable_bit = enable_bit;
    m->steps = 0;
}

board *board_open(const char *image, char *error, int error_size) {
    avr_t *avr = avr_make_mcu_by_name("atmega2560");
    if (!avr) {
        snprintf(error, error_size, "simavr has no atmega2560 core");
        return NULL;
    }
    avr_init(avr);
    avr->frequency = 16000000;
    avr->vcc = avr->avcc = avr->aref = 5000;
    avr->sleep = no_sleep;
    if (load_image(avr, image, error, error_size) != 0) {
        avr_terminate(avr);
        return NULL;
    }
    avr->frequency = 16000000;
    avr->vcc = avr->avcc = avr->aref = 5000;
    board *b = calloc(1, sizeof *b);
    b->avr = avr;
    memset(b->external, 0xFF, sizeof b->external);  /* undriven inputs read high (pull-ups) */
    bus(&b->sensors[0], 'D', 5, 'D', 6);
    bus(&b->sensors[1], 'C', 1, 'C', 3);
    bus(&b->sensors[2], 'H', 2, 'H', 7);
    motor(&b->steppers[0], 'F', 0, 'F', 1, 'D', 7);
    motor(&b->steppers[1], 'F', 6, 'F', 7, 'F', 2);
    motor(&b->steppers[2], 'L', 3, 'L', 1, 'K', 0);
    for (int p = 0; p < PORTS; p++) {
        b->hooks[p].board = b;
        b->hooks[p].port = p;
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(PORT_NAMES[p]), IOPORT_IRQ_REG_PORT),
                                on_port, &b->hooks[p]);
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(PORT_NAMES[p]), IOPORT_IRQ_DIRECTION_ALL),
                                on_direction, &b->hooks[p]);
        apply_inputs(b, p);
    }
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_output, b);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_xon, b);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_xoff, b);
    b->uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    b->uart_xon = 1;
    avr_register_io_write(avr, TCCR0B_ADDRESS, on_tccr0b, b);  /* after the timer's own handler */
    avr_register_io_write(avr, TCCR1B_ADDRESS, on_tccr1b, b);
    b->timsk1_stored_by_us = avr->io[AVR_DATA_TO_IO(TIMSK1_ADDRESS)].w.c == NULL;
    avr_register_io_write(avr, TIMSK1_ADDRESS, on_timsk1, b);
    avr_register_io_write(avr, ADCSRA_ADDRESS, on_adcsra, b);
    /* simavr refuses a second reader (it aborts), so the ADC's own is wrapped in place */
    avr_io_addr_t adcl = AVR_DATA_TO_IO(ADCL_ADDRESS);
    b->adcl_reader = avr->io[adcl].r.c;
    b->adcl_param = avr->io[adcl].r.param;
    if (b->adcl_reader) {
        avr->io[adcl].r.c = on_adcl;
        avr->io[adcl].r.param = b;
    }
    preset(b, MCUSR_PORF);
    return b;
}

/* After power-up or a reset: what the chip's reset leaves that simavr's does not. */
static void preset(board *b, uint8_t reset_cause) {
    /* The chip's reset logic sets the cause's flag in MCUSR (simavr leaves 0): 3.2.0's setup()
     * prints it ("echo: External Reset" after a DTR reset). A bootloader may clear it; the image
     * runs here without one. */
    b->avr->data[MCUSR_ADDRESS] |= reset_cause;
    uint32_t flags = 0;  /* the bytes are ours, not simavr's console's; and no sleeping while polled */
    avr_ioctl(b->avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(b->avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    /* 4.x's Grbl stepper wakes Timer1 in CTC mode with OCR1A still 0 (its reset value): on the chip
     * the compare matches at once and the first interrupt loads the segment's period, but simavr 1.6
     * runs no timer whose period is one cycle (avr_timer_configure: tov_cycles > 1), so the motion
     * never starts. OCR1A = 1 lets it: the first interrupt comes one cycle later than on the chip. */
    b->avr->data[0x88] = 1;
    for (int p = 0; p < PORTS; p++)
        apply_inputs(b, p);
}

/* The reset line pulled (a port open's DTR): the core restarts, the EEPROM and the steps made stay,
 * bytes on the way in are lost. */
void board_reset(board *b) {
    avr_reset(b->avr);
    b->input_count = 0;
    b->input_head = 0;
    b->uart_xon = 1;
    for (int i = 0; i < 3; i++) {
        int32_t steps = b->steppers[i].steps;
        sensor_bus *s = &b->sensors[i];
        uint16_t count = s->count;
        uint32_t transactions = s->transactions;
        bus(s, PORT_NAMES[s->sda_port], s->sda_bit, PORT_NAMES[s->scl_port], s->scl_bit);
        s->count = count;
        s->transactions = transactions;
        b->steppers[i].steps = steps;
    }
    b->servo_rose_at = 0;  /* the cycle count starts again; the last pulse's length stays (the servo holds) */
    memset(b->last_port, 0, sizeof b->last_port);
    b->tccr0b = 0;
    b->tccr1b = 0;  /* the reset cleared the timer: its clock stopped, nothing held */
    b->timer1_parked = 0;
    preset(b, MCUSR_EXTRF);
}

void board_close(board *b) {
    if (!b)
        return;
    avr_terminate(b->avr);
    free(b);
}

/* Run at least ``cycles`` clock cycles; returns the board's cycle count, or 0 once the core has
 * stopped (crashed, or done). */
uint64_t board_run(board *b, uint64_t cycles) {
    avr_t *avr = b->avr;
    uint64_t until = avr->cycle + cycles;
    while (avr->cycle < until) {
        while (b->uart_xon && b->input_count > 0) {
            uint8_t byte = b->input[b->input_head];
            b->input_head = (b->input_head + 1) % INPUT_BYTES;
            b->input_count--;
            avr_raise_irq(b->uart_input, byte);
        }
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed)
            return 0;
    }
    return avr->cycle;
}

uint64_t board_cycle(board *b) { return b->avr->cycle; }

uint32_t board_port_changes(board *b, char port) {
    int p = port_index(port);
    return p < 0 ? 0 : b->port_writes[p];
}

/* A byte of the data space (registers, I/O, RAM), as the firmware reads it. */
uint8_t board_data(board *b, uint16_t address) {
    return address <= b->avr->ramend ? b->avr->data[address] : 0;
}

/* The last pulse the firmware drove on the wrist servo's line in software, microseconds (0: none
 * yet). A pulse from Timer4's hardware PWM (4.x) never shows as a port write: its OCR4A says it. */
uint32_t board_servo_pulse_us(board *b) {
    return b->servo_pulse_cycles / 16u;
}

/* The program counter (a byte address), for finding where a firmware waits. */
uint32_t board_pc(board *b) { return b->avr->pc; }

/* A byte of the data space (registers, I/O, SRAM). */
int board_peek(board *b, int address) {
    return address >= 0 && address <= (int)b->avr->ramend ? b->avr->data[address] : -1;
}

/* Bytes the firmware sent on UART0 since the last call. */
int board_uart_take(board *b, uint8_t *out, int max) {
    int n = b->output_count < max ? b->output_count : max;
    memcpy(out, b->output, (size_t)n);
    memmove(b->output, b->output + n, (size_t)(b->output_count - n));
    b->output_count -= n;
    return n;
}

/* Bytes for the firmware's UART0 (delivered as its receiver takes them); returns how many fit. */
int board_uart_give(board *b, const uint8_t *in, int n) {
    int given = 0;
    while (given < n && b->input_count < INPUT_BYTES) {
        b->input[(b->input_head + b->input_count) % INPUT_BYTES] = in[given++];
        b->input_count++;
    }
    return given;
}

int board_uart_pending(board *b) { return b->input_count; }

void board_steps(board *b, int32_t out[3]) {
    for (int i = 0; i < 3; i++)
        out[i] = b->steppers[i].steps;
}

/* Bit i set: stepper i (base, lower arm, upper arm) is enabled (its EN pin high). */
int board_enabled(board *b) {
    int bits = 0;
    for (int i = 0; i < 3; i++) {
        stepper *m = &b->steppers[i];
        if ((reg_at(b, m->enable_port, 2) >> m->enable_bit) & (reg_at(b, m->enable_port, 1) >> m->enable_bit) & 1)
            bits |= 1 << i;
    }
    return bits;
}

void board_set_counts(board *b, const uint16_t counts[3]) {
    for (int i = 0; i < 3; i++)
        b->sensors[i].count = counts[i] & 0x0FFF;
}

uint32_t board_sensor_transactions(board *b, int sensor) { return b->sensors[sensor].transactions; }

/* Drive an input pin (port letter, bit) high or low. */
int board_set_pin(board *b, char port, int bit, int level) {
    int p = port_index(port);
    if (p < 0 || bit < 0 || bit > 7)
        return -1;
    if (level)
        b->external[p] |= (uint8_t)(1u << bit);
    else
        b->external[p] &= (uint8_t)~(1u << bit);
    apply_inputs(b, p);
    return 0;
}

/* The level the firmware drives on a pin (-1 where it is an input). */
int board_output(board *b, char port, int bit) {
    int p = port_index(port);
    if (p < 0 || bit < 0 || bit > 7)
        return -2;
    if (!((reg_at(b, p, 1) >> bit) & 1))
        return -1;
    return (reg_at(b, p, 2) >> bit) & 1;
}

void board_set_adc_mv(board *b, int channel, int millivolts) {
    if (channel >= 8 && channel < 16)
        b->upper_adc_mv[channel - 8] = (uint16_t)(millivolts < 0 ? 0 : millivolts);
    else if (channel >= 0 && channel < 8)
        avr_raise_irq(avr_io_getirq(b->avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + channel), (uint32_t)millivolts);
}

int board_eeprom_write(board *b, int address, const uint8_t *data, int n) {
    avr_eeprom_desc_t desc = {.ee = (uint8_t *)data, .offset = (uint16_t)address, .size = (uint32_t)n};
    return avr_ioctl(b->avr, AVR_IOCTL_EEPROM_SET, &desc) == -2 ? -1 : 0;  /* simavr 1.6: -2 is its error */
}

int board_eeprom_read(board *b, int address, uint8_t *data, int n) {
    avr_eeprom_desc_t desc = {.ee = data, .offset = (uint16_t)address, .size = (uint32_t)n};
    return avr_ioctl(b->avr, AVR_IOCTL_EEPROM_GET, &desc) == -2 ? -1 : 0;
}
