// MCU port of the motor-board firmware for a TI Stellaris LM3S6965 (Cortex-M3, 256 KiB flash, 64 KiB SRAM;
// also the board QEMU emulates as lm3s6965evb), clocked at 50 MHz from the PLL: UART0 for the link, the two
// quadrature encoder interfaces (QEI0/QEI1) for the encoders, the PWM module for the two H-bridges
// (sign-magnitude, one PWM pair per motor, and one enable output per bridge), ADC0 channel 0 for the battery
// through a 15 V full-scale divider, SysTick for the 100 µs time base, the watchdog timer against a hang. No
// heap; bytes move through fixed ring buffers. See firmware/README.md.
#include <cstddef>
#include <cstdint>

#include "firmware/board.h"
#include "firmware/encoder.h"

// What the firmware last commanded the bridges, kept for a debugger and for tools/test-mcu-qemu, which reads
// it through QEMU's monitor because QEMU does not model the PWM generator. Written only by the port.
extern "C" {
struct AumerDriveRecord {
  std::int16_t duty[2];
  std::uint32_t drivers_enabled;
  std::uint32_t updates;            // set_drive calls: one per wheel and control period while the loop runs
  std::uint32_t tx_frames_dropped;  // frames not sent whole: the transmit buffer was full
  std::uint32_t rx_line_errors;     // bytes received with a framing, parity, break or overrun error
  std::uint32_t replies_dropped;    // replies the board dropped with eight waiting (BoardCounters)
};
volatile AumerDriveRecord aumer_drive_record;
}

namespace {

constexpr aumer::firmware::BoardConfig kConfig{};

// ---- registers (LM3S6965 data sheet) -------------------------------------------------------------------
#define REG(address) (*reinterpret_cast<volatile std::uint32_t*>(address))

constexpr std::uintptr_t kSysCtl = 0x400FE000;
constexpr std::uintptr_t kRis = kSysCtl + 0x050, kMisc = kSysCtl + 0x058, kRcc = kSysCtl + 0x060;
constexpr std::uintptr_t kRcgc0 = kSysCtl + 0x100, kRcgc1 = kSysCtl + 0x104, kRcgc2 = kSysCtl + 0x108;
constexpr std::uintptr_t kGpioA = 0x40004000, kGpioB = 0x40005000, kGpioC = 0x40006000, kGpioD = 0x40007000,
                         kGpioE = 0x40024000, kGpioF = 0x40025000;
constexpr std::uintptr_t kGpioDir = 0x400, kGpioAfsel = 0x420, kGpioPur = 0x510, kGpioPdr = 0x514,
                         kGpioDen = 0x51C;
constexpr std::uintptr_t kUart0 = 0x4000C000;
constexpr std::uintptr_t kQei[2] = {0x4002C000, 0x4002D000};
constexpr std::uintptr_t kPwm = 0x40028000;
constexpr std::uintptr_t kPwmGen[2] = {kPwm + 0x040, kPwm + 0x080};  // generator 0 left, 1 right
constexpr std::uintptr_t kAdc0 = 0x40038000;
constexpr std::uintptr_t kWatchdog = 0x40000000;  // WDT0: LOAD 0x000, CTL 0x008, ICR 0x00C, LOCK 0xC00
constexpr std::uint32_t kWatchdogUnlock = 0x1ACCE551;
constexpr std::uintptr_t kSysTick = 0xE000E010;
constexpr std::uintptr_t kNvicEnable0 = 0xE000E100;

// ---- clock -----------------------------------------------------------------------------------------------
// The EVB's main oscillator is an 8 MHz crystal; the LM3S6965's PLL puts out 200 MHz (the 400 MHz PLL with
// DIV400 is a later family's), so SYSDIV /4 gives 50 MHz, the part's maximum. Everything timed below derives
// from kCpuHz.
constexpr std::uint32_t kRccMoscDis = 1u << 0;
constexpr std::uint32_t kRccOscSrcMask = 3u << 4;  // 0: main oscillator
constexpr std::uint32_t kRccXtalMask = 0xFu << 6, kRccXtal8MHz = 0xEu << 6;
constexpr std::uint32_t kRccBypass = 1u << 11, kRccOen = 1u << 12, kRccPwrdn = 1u << 13;
constexpr std::uint32_t kRccUsePwmDiv = 1u << 20, kRccUseSysDiv = 1u << 22;
constexpr std::uint32_t kRccSysDivShift = 23, kRccSysDivMask = 0xFu << kRccSysDivShift;
constexpr std::uint32_t kPllLockBit = 1u << 6;  // RIS.PLLLRIS, cleared through MISC
constexpr std::uint32_t kPllHz = 200000000;
constexpr std::uint32_t kSysDiv = 4;
constexpr std::uint32_t kCpuHz = kPllHz / kSysDiv;
static_assert(kCpuHz == 50000000, "the LM3S6965 runs at most 50 MHz");

// UART: divisor = clock / (16 · baud), integer part and 6-bit fraction, rounded: 64 · clock / (16 · baud).
constexpr std::uint32_t kBaudDivisorX64 = (kCpuHz * 4 + kConfig.baud / 2) / kConfig.baud;
constexpr std::uint32_t kUartIbrd = kBaudDivisorX64 / 64, kUartFbrd = kBaudDivisorX64 % 64;
static_assert(kUartIbrd == 325 && kUartFbrd == 33, "9600 baud at 50 MHz: 325 + 33/64 (325.52 exact)");
// The time base: 100 µs, a divisor of the control period T_s = 65.6 ms, so every control period is 656
// ticks, as the thesis board's came from its real-time interrupt (Appendix C.1, RTICTL). With a 1 ms tick the
// periods were 65 or 66 ms (the first tick at or after each 65.6 ms), and the wheel speed, counts over the
// nominal period, was off by up to ±0.9 % in a five-period pattern (firmware review).
constexpr std::uint32_t kTickUs = 100;
static_assert(kConfig.control_period_us % kTickUs == 0, "every control period a whole number of ticks");
static_assert(1000000 % kTickUs == 0 && kConfig.control_period_us / kTickUs == 656);
constexpr std::uint32_t kSysTickReload = kCpuHz / (1000000 / kTickUs) - 1;  // 4999
static_assert(kSysTickReload <= 0xFFFFFF, "SysTick is 24 bits");
// The real limit of the transmit path (review): with the FIFOs off the loop hands the UART one byte a wake,
// and it wakes every tick, so it keeps a line busy only up to 10 bits a tick (100 000 baud). A faster line
// needs the TX FIFO or a TX interrupt, not only new divisors.
static_assert(kConfig.baud <= 10 * 1000000 / kTickUs, "the transmit path sends one byte a tick");
constexpr std::uint32_t kPwmLoad =
    kCpuHz / 16000;  // 16 kHz, as the thesis' drivers (§3.2.4); PWM clock = CPU
static_assert(kPwmLoad <= 0x10000, "the PWM counter is 16 bits");
constexpr std::uint32_t kEncoderEdgesPerCount = 2;  // QEI counts both PhA edges: 1024 per 512-slot wheel
// The watchdog timer runs from the system clock: a first time-out (100 ms without a feed) raises its flag, a
// second one with the flag still set resets the chip, which comes back with the drivers off. The main loop
// feeds it every pass (at least every 100 µs tick).
constexpr std::uint32_t kWatchdogLoad = kCpuHz / 10;

// ---- pins ------------------------------------------------------------------------------------------------
// LM3S6965 pin assignment (data sheet signal table; the same in StellarisWare's pin_map.h, PART_LM3S6965):
//   U0Rx PA0, U0Tx PA1                   the link
//   PWM0 PF0, PWM1 PD1                   generator 0: left bridge IN1 / IN2
//   PWM2 PB0, PWM3 PB1                   generator 1: right bridge IN1 / IN2
//   PhA0 PC4, PhB0 PC7                   QEI0: left encoder (PC6 is CCP3, not PhB0)
//   PhA1 PE3, PhB1 PE2                   QEI1: right encoder
//   PD2, PD3 (GPIO outputs)              left / right bridge enable (the L298's ENA / ENB)
// ADC0 (AIN0) is a dedicated analog pin with no GPIO function. The index inputs (IDX0 PD0, IDX1 PF1) and the
// PWM fault input (PD6) are not used. None of these pins is JTAG-locked.
// Bridge states (PROTOCOL.md): enable low, the motor terminals float: <E0> coasts. Enable high with both
// inputs low: on the L298 a fast stop (brake), the watchdog's and a zero duty's. (A bridge whose both-low
// state coasts, as a DRV8833's, would coast on the watchdog too: the port is for the L298 of §3.2.4.) The
// enables are driven low first thing in main, before the clock is set up, and the bridge inputs get their
// pull-downs first thing in init; the board needs external pull-downs on all of them as well, so the bridges
// stay off while the part is held in reset.
struct AltPins {
  std::uintptr_t port;
  std::uint32_t pins;
};
constexpr AltPins kAltPins[] = {
    {kGpioA, (1u << 0) | (1u << 1)}, {kGpioB, (1u << 0) | (1u << 1)},
    {kGpioC, (1u << 4) | (1u << 7)}, {kGpioD, 1u << 1},
    {kGpioE, (1u << 2) | (1u << 3)}, {kGpioF, 1u << 0},
};
constexpr std::uint32_t kRcgc2Ports = 0x3F;                   // GPIO A–F
constexpr std::uint32_t kEnablePins = (1u << 2) | (1u << 3);  // PD2 left, PD3 right
// GPIODATA is written through an address mask: bits 9:2 of the address select the pins a write changes.
constexpr std::uintptr_t kEnableData = kGpioD + (kEnablePins << 2);

// PWM generator actions (PWMnGENA/B): 2 drives low, 3 drives high; ACTLOAD bits 3:2, ACTCMPAD 7:6, ACTCMPBD
// 11:10.
constexpr std::uint32_t kGenLow = 0x008;     // low at every load: held low
constexpr std::uint32_t kGenAPulse = 0x08C;  // high at load, low at CMPA counting down
constexpr std::uint32_t kGenBPulse = 0x80C;  // high at load, low at CMPB counting down
constexpr std::uintptr_t kGenCtl = 0x000, kGenLoad = 0x010, kGenCmpA = 0x018, kGenCmpB = 0x01C,
                         kGenGenA = 0x020, kGenGenB = 0x024;

// Runs the system from the PLL (data sheet §6.3, "Initialization and Configuration"). False if the PLL never
// locks (no crystal): then nothing timed would be right, and the caller stops.
bool init_clock() {
  std::uint32_t rcc = REG(kRcc);
  // 1. Run from the raw oscillator while the PLL is set up.
  rcc = (rcc | kRccBypass) & ~kRccUseSysDiv;
  REG(kRcc) = rcc;
  // Start the main oscillator while still running from the internal one, and let the crystal settle.
  rcc &= ~kRccMoscDis;
  REG(kRcc) = rcc;
  for (volatile std::uint32_t i = 0; i < 50000; i = i + 1) {  // ≥ 4 ms at the 12 MHz internal oscillator
  }
  // 2. Main oscillator as the source, its crystal value, PLL and its output powered.
  rcc &= ~(kRccOscSrcMask | kRccXtalMask | kRccPwrdn | kRccOen | kRccUsePwmDiv);
  rcc |= kRccXtal8MHz;
  REG(kMisc) = kPllLockBit;  // a stale lock flag must not pass step 4
  REG(kRcc) = rcc;
  // 3. The system divider.
  rcc = (rcc & ~kRccSysDivMask) | ((kSysDiv - 1) << kRccSysDivShift) | kRccUseSysDiv;
  REG(kRcc) = rcc;
  // 4. Wait for the PLL to lock (≤ 0.5 ms on silicon).
  bool locked = false;
  for (std::uint32_t spin = 0; spin < 1000000 && !locked; ++spin)
    locked = REG(kRis) & kPllLockBit;
  if (!locked) return false;
  // 5. Switch the system clock to the PLL.
  REG(kRcc) = rcc & ~kRccBypass;
  return true;
}

// ---- interrupt-fed ring buffers --------------------------------------------------------------------------
template <std::size_t N, typename T = std::uint8_t>
struct Ring {
  volatile std::uint16_t head = 0, tail = 0;
  T data[N];
  // Room for n more elements (one slot stays empty to tell full from empty).
  std::size_t room() const { return (tail + N - head - 1) % N; }
  std::size_t size() const { return (head + N - tail) % N; }
  bool push(T b) {
    const std::uint16_t next = static_cast<std::uint16_t>((head + 1) % N);
    if (next == tail)
      return false;  // full: the byte is dropped (and the frame it belongs to fails its check)
    data[head] = b;
    head = next;
    return true;
  }
  bool pop(T& b) {
    if (tail == head) return false;
    b = data[tail];
    tail = static_cast<std::uint16_t>((tail + 1) % N);
    return true;
  }
};

// Received: the byte in bits 7:0, and kRxError when the UART flagged it (DR bits 11:8: OE BE PE FE).
constexpr std::uint16_t kRxError = 0x100;
Ring<256, std::uint16_t> g_rx;
Ring<512> g_tx;
volatile std::uint64_t g_now_us = 0;

class Lm3s6965Port final : public aumer::firmware::BoardPort {
 public:
  void init() {
    REG(kRcgc0) |= (1u << 20) | (1u << 16) | (1u << 3);  // PWM, ADC0, watchdog
    REG(kRcgc1) |= (1u << 0) | (1u << 8) | (1u << 9);    // UART0, QEI0, QEI1
    REG(kRcgc2) |= kRcgc2Ports;
    (void)REG(kRcgc2);  // a peripheral is reachable 3 clocks after its gate opens: this read spends them
    // The bridge enables first: outputs, low (bridges off), with their pull-downs.
    REG(kGpioD + kGpioPdr) |= kEnablePins;
    REG(kEnableData) = 0;
    REG(kGpioD + kGpioDir) |= kEnablePins;
    REG(kGpioD + kGpioDen) |= kEnablePins;
    // Pins to their peripheral: alternate function and digital enable (outputs stay low until PWM is on);
    // the PWM pins pulled down too.
    for (const AltPins& group : kAltPins) {
      if (group.port != kGpioA && group.port != kGpioC && group.port != kGpioE)  // PWM ports B, D, F
        REG(group.port + kGpioPdr) |= group.pins;
      REG(group.port + kGpioAfsel) |= group.pins;
      REG(group.port + kGpioDen) |= group.pins;
    }
    // U0Rx pulled up: a pin left floating reads noise as bytes and line errors (a TTL link whose adapter is
    // unplugged or unpowered: NAK traffic, rejected frames); pulled up it idles high, a quiet line. A driven
    // line (an RS-232 transceiver, a powered adapter) is not affected.
    REG(kGpioA + kGpioPur) |= 1u << 0;
    // UART0 at the configured baud rate, 8N1.
    REG(kUart0 + 0x030) = 0;  // CTL off while configuring
    REG(kUart0 + 0x024) = kUartIbrd;
    REG(kUart0 + 0x028) = kUartFbrd;
    REG(kUart0 + 0x02C) = 0x60;       // LCRH (latches the divisors): 8 bits, no parity, 1 stop, FIFOs off
    REG(kUart0 + 0x038) = (1u << 4);  // IM: receive interrupt
    REG(kUart0 + 0x030) = 0x301;      // CTL: RXE, TXE, UARTEN
    REG(kNvicEnable0) = (1u << 5);    // UART0 is IRQ 5
    // Encoders: QEI enabled, quadrature, PhA edges, position counter free-running over 32 bits.
    for (std::uintptr_t qei : kQei) {
      REG(qei + 0x00C) = 0xFFFFFFFFu;  // MAXPOS
      REG(qei + 0x000) = 0x1;          // CTL: ENABLE
    }
    // PWM generators 0 (left) and 1 (right): count down from LOAD; both bridge inputs held low to start.
    for (std::uintptr_t gen : kPwmGen) {
      REG(gen + kGenLoad) = kPwmLoad - 1;
      REG(gen + kGenCmpA) = kPwmLoad - 1;
      REG(gen + kGenCmpB) = kPwmLoad - 1;
      REG(gen + kGenGenA) = kGenLow;
      REG(gen + kGenGenB) = kGenLow;
      REG(gen + kGenCtl) = 0x1;  // enable
    }
    REG(kPwm + 0x008) = 0;  // ENABLE: PWM0–3 outputs off
    // ADC0 sample sequencer 3: one sample of channel 0, processor triggered.
    REG(kAdc0 + 0x000) = 0;        // ACTSS off
    REG(kAdc0 + 0x0A0) = 0;        // SSMUX3: AIN0
    REG(kAdc0 + 0x0A4) = 0x6;      // SSCTL3: END0 | IE0
    REG(kAdc0 + 0x000) = 1u << 3;  // ACTSS: SS3 on
    // SysTick: 100 µs from the CPU clock.
    REG(kSysTick + 0x4) = kSysTickReload;
    REG(kSysTick + 0x8) = 0;
    REG(kSysTick + 0x0) = 0x7;  // CLKSOURCE | TICKINT | ENABLE
    // The watchdog: armed for a reset (RESEN), counting (INTEN, which only a reset clears), locked.
    REG(kWatchdog + 0xC00) = kWatchdogUnlock;
    REG(kWatchdog + 0x000) = kWatchdogLoad;
    REG(kWatchdog + 0x008) = 0x3;  // RESEN | INTEN
    REG(kWatchdog + 0xC00) = 0;
  }
  // Reloads the watchdog (a write to ICR clears its flag and reloads LOAD).
  static void feed_watchdog() {
    REG(kWatchdog + 0xC00) = kWatchdogUnlock;
    REG(kWatchdog + 0x00C) = 1;
    REG(kWatchdog + 0xC00) = 0;
  }

  std::int32_t encoder_counts(int wheel) override {
    // Continuous across the register's wrap (firmware/encoder.h): read in the main loop only.
    return edge_counters_[wheel].counts(REG(kQei[wheel] + 0x008));
  }
  void set_drive(int wheel, std::int16_t duty) override {
    const std::uintptr_t gen = kPwmGen[wheel];
    const std::uint32_t magnitude =
        static_cast<std::uint32_t>(duty < 0 ? -duty : duty) * (kPwmLoad - 1) / 255u;
    // Sign-magnitude: the pulse on IN1 forwards, on IN2 backwards, the other input held low. Zero duty holds
    // both low outright (a compare equal to LOAD is not relied upon to mean "never high").
    REG(gen + kGenCmpA) = kPwmLoad - 1 - magnitude;
    REG(gen + kGenCmpB) = kPwmLoad - 1 - magnitude;
    REG(gen + kGenGenA) = duty > 0 ? kGenAPulse : kGenLow;
    REG(gen + kGenGenB) = duty < 0 ? kGenBPulse : kGenLow;
    aumer_drive_record.duty[wheel] = duty;
    aumer_drive_record.updates = aumer_drive_record.updates + 1;
  }
  void enable_drivers(bool on) override {
    // Off: the bridges' enables low (the motors coast) and the PWM outputs held low.
    if (!on) REG(kEnableData) = 0;
    REG(kPwm + 0x008) = on ? 0xFu : 0u;
    if (on) REG(kEnableData) = kEnablePins;
    aumer_drive_record.drivers_enabled = on;
  }
  std::uint16_t battery_millivolts() override {
#ifdef AUMER_QEMU_ADC_STANDIN
    // QEMU test image only (firmware/mcu/build.sh --qemu-adc-standin, build/firmware-mcu-qemu/): QEMU does
    // not model the processor-triggered ADC, so the battery would read 0 V (state E, <E1> refused). Never in
    // the image for the board.
    return 12600;
#else
    // The mean of four conversions (a sample lands at a random phase of the PWM's load current), each
    // waited for. A conversion that never completes reads 0 V: an ADC that died must not repeat its last
    // good reading for ever (review), and four such readings in a row are state E, which cuts the drive.
    std::uint32_t sum = 0;
    int taken = 0;
    for (int k = 0; k < 4; ++k) {
      REG(kAdc0 + 0x028) = 1u << 3;  // PSSI: start SS3
      int spin = 0;
      while (spin < 10000 && !(REG(kAdc0 + 0x004) & (1u << 3)))
        ++spin;
      if (spin == 10000) break;           // no conversion (a dead ADC, or QEMU's): do not wait four times
      sum += REG(kAdc0 + 0x0A8) & 0x3FF;  // SSFIFO3, 10 bits of 3 V
      REG(kAdc0 + 0x00C) = 1u << 3;       // ISC
      ++taken;
    }
    return taken ? static_cast<std::uint16_t>(sum * 15000u / (1024u * taken)) : 0;
#endif
  }
  std::size_t uart_pending() override {
    return g_tx.size();
  }
  void uart_write(const char* data, std::size_t length) override {
    // A frame goes whole or not at all: a frame cut by a full buffer is garbage on the line (review: a
    // flood of requests filled it and single bytes were dropped mid-frame).
    if (g_tx.room() < length) {
      aumer_drive_record.tx_frames_dropped = aumer_drive_record.tx_frames_dropped + 1;
      return;
    }
    for (std::size_t i = 0; i < length; ++i)
      g_tx.push(static_cast<std::uint8_t>(data[i]));
  }

 private:
  aumer::firmware::EdgeCounter edge_counters_[2] = {aumer::firmware::EdgeCounter(kEncoderEdgesPerCount),
                                                    aumer::firmware::EdgeCounter(kEncoderEdgesPerCount)};
};

Lm3s6965Port g_port;

}  // namespace

extern "C" void SysTick_Handler() {
  g_now_us = g_now_us + kTickUs;
}

extern "C" void UART0_Handler() {
  REG(kUart0 + 0x044) = (1u << 4);  // clear first: a byte arriving while draining raises it again
  while (!(REG(kUart0 + 0x018) & (1u << 4))) {
    const std::uint32_t dr = REG(kUart0 + 0x000);
    const bool error = dr & 0xF00u;      // OE BE PE FE: the byte is not what was sent
    if (error) REG(kUart0 + 0x004) = 0;  // ECR: clear the error flags
    g_rx.push(static_cast<std::uint16_t>((dr & 0xFFu) | (error ? kRxError : 0u)));
  }
}

// The drive cut at the registers, for the fault handlers (firmware/mcu/startup.cpp), whatever state the
// program is in: the bridges' enables low, the PWM outputs off.
extern "C" void aumer_cut_drive() {
  REG(kEnableData) = 0;
  REG(kPwm + 0x008) = 0;
}

// The bridge enables low before anything else, on the internal oscillator that runs from reset (GPIO needs no
// PLL): from reset through the crystal's settling and the PLL's lock, about 40 ms, and for good if it never
// locks, they were floating inputs held low only by the board's pull-downs (MCU review).
static void bridges_off_at_reset() {
  REG(kRcgc2) |= 1u << 3;  // GPIO port D
  (void)REG(kRcgc2);       // three clocks before the port answers
  REG(kGpioD + kGpioPdr) |= kEnablePins;
  REG(kEnableData) = 0;
  REG(kGpioD + kGpioDir) |= kEnablePins;
  REG(kGpioD + kGpioDen) |= kEnablePins;
}

int main() {
  bridges_off_at_reset();
  if (!init_clock()) {
    for (;;) {  // no PLL lock: no link and wrong timing; the enables stay low, the PWM unclocked
    }
  }
  g_port.init();
  static aumer::firmware::Board board(kConfig, g_port);
  for (;;) {
    Lm3s6965Port::feed_watchdog();
    // The tick's 64-bit time read as one: SysTick may interrupt between two 32-bit loads.
    std::uint64_t now;
    do {
      now = g_now_us;
    } while (now != g_now_us);
    std::uint16_t received;
    while (g_rx.pop(received)) {
      if (received & kRxError) {
        aumer_drive_record.rx_line_errors = aumer_drive_record.rx_line_errors + 1;
        board.receive_error();
      } else {
        board.receive(static_cast<char>(received), now);
      }
    }
    board.service(now);
    aumer_drive_record.replies_dropped = board.counters().replies_dropped;
    std::uint8_t byte;
    while (!(REG(kUart0 + 0x018) & (1u << 5)) && g_tx.pop(byte))
      REG(kUart0 + 0x000) = byte;  // while TX not full
    __asm volatile("wfi");         // sleep until the next tick or byte
  }
}
