/* sensor_sketch.h: the Arduino glue shared by the two sensor emulator sketches (header-only, C++).
 *
 * A sketch defines its chip object and these hooks, then includes this file:
 *   FW_CHIP_NAME   HELLO node name, e.g. "lis3mdl"
 *   fw_chip_tick(uint64_t now_us) -> int      run the chip model (fw_<chip>_tick)
 *   fw_chip_model() -> sm_state_t *           the chip's sensor model
 * Serial link: CHP frames at FW_BAUD (1 Mbaud) from classrt (TRUTH, SENSOR_CONFIG, FAULT); the
 * emulator sends HELLO at boot and when it receives a HELLO, HEARTBEAT every second, and in
 * stream mode (pin D3 strapped to GND) a SENSOR frame for every new sample.
 */
#ifndef FW_SENSOR_SKETCH_H
#define FW_SENSOR_SKETCH_H

#include <Arduino.h>

extern "C" {
#include "chp.h"
#include "fw_node/fw_node.h"
#include "twi_slave.h"
}

#ifndef FW_BAUD
#define FW_BAUD 1000000UL
#endif
#define FW_PIN_ADDR_SEL 2   /* SA1/SDO strap: open (pull-up) = high address, GND = low address */
#define FW_PIN_STREAM 3     /* GND = stream mode: SENSOR frames on the serial port */

static fw_node_t fw_node;
static uint16_t fw_tx_seq;
static uint8_t fw_stream;
static uint32_t fw_last_heartbeat_ms;
static uint8_t fw_txbuf[48];

static void fw_send(int n)
{
    if (n > 0) Serial.write(fw_txbuf, (size_t)n);
}

static void fw_send_hello(void)
{
    fw_send(fw_node_hello_frame(CHP_ROLE_SENSOR_EMULATOR, FW_CHIP_NAME, fw_tx_seq++,
                                fw_simclock_now(&fw_node.clock, micros()), fw_txbuf, sizeof fw_txbuf));
}

static void fw_send_heartbeat(void)
{
    chp_heartbeat_t m;
    m.state = fw_node.clock.synced ? CHP_RUN_STATE_RUNNING : CHP_RUN_STATE_IDLE;
    m.uptime_ms = millis();
    m.rx_ok = fw_node.dec.frames;
    uint32_t rej = 0;
    for (uint8_t i = 0; i < CHP_N_REJECT; i++) rej += fw_node.dec.rejected[i];
    m.rx_rejected = rej + fw_node.n_refused;
    fw_send(chp_heartbeat_encode(&m, fw_tx_seq++, fw_simclock_now(&fw_node.clock, micros()), fw_txbuf,
                                 sizeof fw_txbuf));
}

/* The address strap, read once at boot. */
static uint8_t fw_strap_high(void)
{
    pinMode(FW_PIN_ADDR_SEL, INPUT_PULLUP);
    pinMode(FW_PIN_STREAM, INPUT_PULLUP);
    delayMicroseconds(50);
    fw_stream = digitalRead(FW_PIN_STREAM) == LOW;
    return digitalRead(FW_PIN_ADDR_SEL) == HIGH;
}

static void fw_sensor_setup(fw_regmap_t *rm)
{
    fw_node.us_per_byte = (uint16_t)(10000000UL / FW_BAUD);  /* 8N1: 10 bits per byte */
    Serial.begin(FW_BAUD);
    twi_slave_begin(fw_node.i2c_address, rm);
    fw_send_hello();
}

static void fw_sensor_loop(void)
{
    int budget = 64;  /* bytes per pass, so that a busy link cannot starve the chip */
    while (budget-- > 0 && Serial.available() > 0) {
        chp_frame_t other;
        int r = fw_node_rx(&fw_node, (uint8_t)Serial.read(), micros(), &other);
        if (r == FW_NODE_ADDRESS) twi_slave_set_address(fw_node.i2c_address);
        else if (r == FW_NODE_OTHER && other.id == CHP_HELLO_ID) fw_send_hello();
    }
    uint64_t now = fw_simclock_now(&fw_node.clock, micros());
    int rc = fw_chip_tick(now);
    if (fw_stream && (rc == SM_NEW || rc == SM_OVERRUN)) {
        const sm_state_t *sm = fw_chip_model();
        fw_send(fw_node_sensor_frame(&fw_node, sm->out_counts, sm_flags(sm), sm->out_t_us, fw_tx_seq++, fw_txbuf,
                                     sizeof fw_txbuf));
    }
    uint32_t ms = millis();
    if ((uint32_t)(ms - fw_last_heartbeat_ms) >= 1000u) {
        fw_last_heartbeat_ms = ms;
        fw_send_heartbeat();
    }
}

#endif /* FW_SENSOR_SKETCH_H */
