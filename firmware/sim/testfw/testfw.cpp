/* testfw.cpp: a tiny Arduino Wire slave used to check the simavr harness itself, independent
 * of the real sketches (firmware/arduino_mag, arduino_gyro, helmholtz).
 *
 * I2C slave at 0x1E with a 64-byte register file: WHO_AM_I (0x0F) = 0x3D, register i = i ^ 0x5A
 * otherwise, writes store; the ST auto-increment rule (bit 7 of the sub-address). Wire's
 * onRequest fills the whole rest of the file, as an emulator built on Wire has to.
 * Serial at 115200 Bd echoes every byte + 1. Pin 9 PWM = analogRead(A0) / 4, pin 8 (PB0) high
 * when A0 reads above 512: lets the harness test its ADC and PWM paths.
 */
#include <Arduino.h>
#include <Wire.h>

static volatile uint8_t regs[64];
static volatile uint8_t ptr;
static volatile uint8_t autoinc;

static void on_receive(int n)
{
    if (n <= 0) return;
    uint8_t sub = (uint8_t)Wire.read();
    ptr = sub & 0x3F;
    autoinc = sub & 0x80;
    while (Wire.available()) {
        regs[ptr] = (uint8_t)Wire.read();
        if (autoinc) ptr = (ptr + 1) & 0x3F;
    }
}

static void on_request(void)
{
    uint8_t buf[32];
    uint8_t p = ptr;
    for (uint8_t i = 0; i < sizeof buf; i++) {
        buf[i] = regs[p];
        if (autoinc) p = (p + 1) & 0x3F;
    }
    Wire.write(buf, sizeof buf);
}

void setup()
{
    for (uint8_t i = 0; i < 64; i++) regs[i] = i ^ 0x5A;
    regs[0x0F] = 0x3D;
    Serial.begin(115200);
    Wire.begin(0x1E);
    Wire.onReceive(on_receive);
    Wire.onRequest(on_request);
    pinMode(8, OUTPUT);
}

void loop()
{
    while (Serial.available()) Serial.write((uint8_t)(Serial.read() + 1));
    int a = analogRead(A0);
    analogWrite(9, a / 4);
    digitalWrite(8, a > 512 ? HIGH : LOW);
}
