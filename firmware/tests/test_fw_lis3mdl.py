"""LIS3MDL register model (firmware/lib/lis3mdl) against the datasheet, ST DocID024204 Rev 6:
register map and reset values (table 16), CTRL_REG1..5 bit fields (section 8), full-scale
sensitivities (table 3: 6842/3421/2281/1711 LSB/gauss), ODR table (table 20), I2C sub-address
auto-increment (section 5.1.1: MSb of SUB), STATUS_REG bits (section 8.8)."""
import pytest

GAUSS = 1e-4  # T

WHO, R1, R2, R3, R4, R5, STATUS, OUT = 0x0F, 0x20, 0x21, 0x22, 0x23, 0x24, 0x27, 0x28
AI = 0x80


@pytest.fixture
def mag(fw, i2c_factory):
    ffi, lib = fw
    cfg = ffi.new("sm_config_t *")
    lib.sm_config_default(cfg, 1.0, -32768, 32767)
    d = ffi.new("fw_lis3mdl_t *")
    assert lib.fw_lis3mdl_init(d, 0x1E, cfg) == 0
    return d, i2c_factory(lib.fw_lis3mdl_regmap(d))



def continuous(bus, r1=0x1C):  # 80 Hz
    bus.write(R1, [r1])
    bus.write(R3, [0x00])


def test_address_validation(fw):
    ffi, lib = fw
    cfg = ffi.new("sm_config_t *")
    lib.sm_config_default(cfg, 1.0, -32768, 32767)
    d = ffi.new("fw_lis3mdl_t *")
    assert lib.fw_lis3mdl_init(d, 0x1C, cfg) == 0
    assert lib.fw_lis3mdl_init(d, 0x1D, cfg) == lib.SM_E_ARG


def test_who_am_i_and_reset_values(fw, mag):
    _, bus = mag
    assert bus.read1(WHO) == 0x3D
    assert bus.read(R1 | AI, 5) == [0x10, 0x00, 0x03, 0x00, 0x00]
    assert bus.read1(0x30) == 0xE8  # INT_CFG
    assert bus.read1(STATUS) == 0x00


def test_read_only_and_reserved(fw, mag):
    ffi, lib = fw
    d, bus = mag
    rm = lib.fw_lis3mdl_regmap(d)
    bus.write(WHO, [0x00])
    assert bus.read1(WHO) == 0x3D and rm.n_ro_writes == 1
    for reg in list(range(0x00, 0x0F)) + list(range(0x10, 0x20)) + [0x25, 0x26] + list(range(0x34, 0x40)):
        bus.write(reg, [0xA5])
        assert bus.read1(reg) == 0x00, hex(reg)
    assert rm.n_rsv_writes == 15 + 16 + 2 + 12
    bus.write(STATUS, [0xFF])
    assert bus.read1(STATUS) == 0x00


def test_ctrl_writable_bits(fw, mag):
    _, bus = mag
    bus.write(R1 | AI, [0xFF, 0x6F & ~0x04, 0xFF, 0xFF, 0xFF])  # no SOFT_RST in this burst
    assert bus.read(R1 | AI, 5) == [0xFF, 0x60, 0x27, 0x0E, 0xC0]
    bus.write(0x30, [0xFF])  # INT_CFG: XIEN YIEN ZIEN 0 1 IEA LIR IEN (bit 4 reads 0, bit 3 reads 1)
    assert bus.read1(0x30) == 0xEF
    bus.write(0x30, [0x00])
    assert bus.read1(0x30) == 0x08


def test_without_autoincrement_every_byte_hits_one_register(fw, mag):
    _, bus = mag
    bus.write(R4, [0x02, 0x04, 0x0C])  # all to CTRL_REG4, the last wins; CTRL_REG5 untouched
    assert bus.read(R4 | AI, 2) == [0x0C, 0x00]
    assert bus.read(WHO, 3) == [0x3D, 0x3D, 0x3D]


@pytest.mark.parametrize("fs,sens", [(0, 6842), (1, 3421), (2, 2281), (3, 1711)])
def test_full_scale_sensitivity(fw, mag, fs, sens):
    ffi, lib = fw
    d, bus = mag
    bus.write(R2, [fs << 5])
    continuous(bus)
    assert lib.fw_lis3mdl_lsb_t(d) == pytest.approx(GAUSS / sens, rel=1e-7)
    lib.fw_lis3mdl_push_truth(d, 0, [1.0 * GAUSS, -1.0 * GAUSS, 0.5 * GAUSS])
    lib.fw_lis3mdl_tick(d, 0)
    half = sens / 2
    assert bus.read_xyz(OUT) == [sens, -sens, int(half + 0.5) if half % 1 == 0.5 else round(half)]


def test_saturation_and_negative_rounding(fw, mag):
    ffi, lib = fw
    d, bus = mag
    continuous(bus)
    lib.fw_lis3mdl_push_truth(d, 0, [5.0 * GAUSS, -5.0 * GAUSS, -2.5 * GAUSS / 6842])
    lib.fw_lis3mdl_tick(d, 0)
    assert bus.read_xyz(OUT) == [32767, -32768, -3]  # -2.5 LSB -> -3


def test_little_and_big_endian(fw, mag):
    ffi, lib = fw
    d, bus = mag
    continuous(bus)
    lib.fw_lis3mdl_push_truth(d, 0, [0x1234 * GAUSS / 6842, -2 * GAUSS / 6842, 0.0])
    lib.fw_lis3mdl_tick(d, 0)
    assert bus.read(OUT | AI, 4) == [0x34, 0x12, 0xFE, 0xFF]
    bus.write(R4, [0x02])  # BLE
    assert bus.read(OUT | AI, 4) == [0x12, 0x34, 0xFF, 0xFE]


@pytest.mark.parametrize("r1,period", [(0x00, 1_600_000), (0x04, 800_000), (0x08, 400_000), (0x0C, 200_000),
                                       (0x10, 100_000), (0x14, 50_000), (0x18, 25_000), (0x1C, 12_500),
                                       (0x02, 1000), (0x22, 1786), (0x42, 3333), (0x62, 6452)])
def test_odr_table(fw, mag, r1, period):
    ffi, lib = fw
    d, bus = mag
    bus.write(R1, [r1])
    assert lib.fw_lis3mdl_odr_period_us(d) == period


def test_data_ready_follows_odr_and_overrun(fw, mag):
    ffi, lib = fw
    d, bus = mag
    continuous(bus)  # 80 Hz: a sample every 12.5 ms
    lib.fw_lis3mdl_push_truth(d, 0, [0.1 * GAUSS, 0.2 * GAUSS, 0.3 * GAUSS])
    lib.fw_lis3mdl_tick(d, 0)
    assert bus.read1(STATUS) == 0x0F  # ZYXDA + ZDA YDA XDA
    bus.read_xyz(OUT)
    assert bus.read1(STATUS) == 0x00
    lib.fw_lis3mdl_tick(d, 12_499)
    assert bus.read1(STATUS) == 0x00
    lib.fw_lis3mdl_tick(d, 12_500)
    assert bus.read1(STATUS) == 0x0F
    lib.fw_lis3mdl_tick(d, 25_000)  # not read in between: overrun on every axis
    assert bus.read1(STATUS) == 0xFF
    bus.read(OUT | AI, 2)  # X read: XDA and XOR clear, the others stay
    assert bus.read1(STATUS) == 0xEE
    bus.read_xyz(OUT)
    assert bus.read1(STATUS) == 0x00


def test_power_down_and_single_mode(fw, mag):
    ffi, lib = fw
    d, bus = mag
    lib.fw_lis3mdl_push_truth(d, 0, [0.1 * GAUSS, 0.0, 0.0])
    lib.fw_lis3mdl_tick(d, 0)
    lib.fw_lis3mdl_tick(d, 300_000)
    assert bus.read1(STATUS) == 0x00 and bus.read_xyz(OUT) == [0, 0, 0]  # reset state: power-down
    bus.write(R1, [0x1C])
    bus.write(R3, [0x01])  # single conversion at 310 ms
    lib.fw_lis3mdl_tick(d, 310_000)
    lib.fw_lis3mdl_tick(d, 312_500)
    assert bus.read1(STATUS) == 0x0F and bus.read_xyz(OUT) == [684, 0, 0]
    assert bus.read1(R3) & 0x03 == 0x03  # back to idle
    lib.fw_lis3mdl_tick(d, 400_000)
    assert bus.read1(STATUS) == 0x00


def test_block_data_update(fw, mag):
    ffi, lib = fw
    d, bus = mag
    continuous(bus)
    bus.write(R5, [0x40])  # BDU
    lib.fw_lis3mdl_push_truth(d, 0, [0x0101 * GAUSS / 6842, 0.0, 0.0])
    lib.fw_lis3mdl_tick(d, 0)
    assert bus.read1(OUT) == 0x01  # X_L of sample 0
    lib.fw_lis3mdl_push_truth(d, 1, [0x0202 * GAUSS / 6842, 0.0, 0.0])
    lib.fw_lis3mdl_tick(d, 12_500)  # sample 1 held: X is half read
    assert bus.read1(OUT + 1) == 0x01  # X_H still of sample 0
    assert bus.read1(OUT) == 0x02 and bus.read1(OUT + 1) == 0x02  # sample 1 published after the pair
    bus.write(R5, [0x00])  # without BDU the MSB would come from the new sample
    bus.read1(OUT)
    lib.fw_lis3mdl_push_truth(d, 2, [0x0303 * GAUSS / 6842, 0.0, 0.0])
    lib.fw_lis3mdl_tick(d, 25_000)
    assert bus.read1(OUT + 1) == 0x03


def test_fast_read_skips_lsbs(fw, mag):
    ffi, lib = fw
    d, bus = mag
    continuous(bus)
    bus.write(R5, [0x80])
    lib.fw_lis3mdl_push_truth(d, 0, [0x1100 * GAUSS / 6842, 0x2200 * GAUSS / 6842, 0x3300 * GAUSS / 6842])
    lib.fw_lis3mdl_tick(d, 0)
    assert bus.read((OUT + 1) | AI, 3) == [0x11, 0x22, 0x33]


def test_soft_reset(fw, mag):
    _, bus = mag
    bus.write(R1 | AI, [0x7C, 0x60, 0x00, 0x0C, 0x40])
    bus.write(R2, [0x04])
    assert bus.read(R1 | AI, 5) == [0x10, 0x00, 0x03, 0x00, 0x00]
