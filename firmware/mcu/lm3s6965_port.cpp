// MCU port of the motor-board firmware for a TI Stellaris LM3S6965 (Cortex-M3, 50 MHz, 256 KiB flash,
// 64 KiB SRAM; also the board QEMU emulates as lm3s6965evb): UART0 for the link, the two quadrature encoder
// interfaces (QEI0/QEI1) for the encoders, the PWM module for the two H-bridges (sign-magnitude, one PWM
// pair per motor, PWM outputs disabled = bridge off = coast), ADC0 channel 0 for the battery through a
// 15 V full-scale divider, SysTick for the 1 ms time base. No heap; bytes move through fixed ring buffers.
#include <cstddef>
#include <cstdint>

#include "firmware/board.h"

namespace {

// ---- registers (LM3S6965 data sheet) -------------------------------------------------------------------
#define REG(address) (*reinterpret_cast<volatile std::uint32_t*>(address))

constexpr std::uintptr_t kSysCtl = 0x400FE000;
constexpr std::uintptr_t kRcgc0 = kSysCtl + 0x100, kRcgc1 = kSysCtl + 0x104, kRcgc2 = kSysCtl + 0x108;
constexpr std::uintptr_t kGpioA = 0x40004000;  // PA0/PA1: U0Rx/U0Tx
constexpr std::uintptr_t kUart0 = 0x4000C000;
constexpr std::uintptr_t kQei[2] = {0x4002C000, 0x4002D000};
constexpr std::uintptr_t kPwm = 0x40028000;
constexpr std::uintptr_t kAdc0 = 0x40038000;
constexpr std::uintptr_t kSysTick = 0xE000E010;
constexpr std::uintptr_t kNvicEnable0 = 0xE000E100;

constexpr std::uint32_t kCpuHz = 50000000;
constexpr std::uint32_t kPwmLoad = kCpuHz / 16000;  // 16 kHz, as the thesis' drivers (§3.2.4)
constexpr std::uint32_t kEncoderEdgesPerCount = 2;  // QEI counts both PhA edges: 1024 per 512-slot wheel

// ---- interrupt-fed ring buffers --------------------------------------------------------------------------
template <std::size_t N>
struct Ring {
  volatile std::uint16_t head = 0, tail = 0;
  std::uint8_t data[N];
  bool push(std::uint8_t b) {
    const std::uint16_t next = static_cast<std::uint16_t>((head + 1) % N);
    if (next == tail)
      return false;  // full: the byte is dropped (and the frame it belongs to fails its check)
    data[head] = b;
    head = next;
    return true;
  }
  bool pop(std::uint8_t& b) {
    if (tail == head) return false;
    b = data[tail];
    tail = static_cast<std::uint16_t>((tail + 1) % N);
    return true;
  }
};

Ring<256> g_rx;
Ring<512> g_tx;
volatile std::uint64_t g_now_us = 0;

class Lm3s6965Port final : public aumer::firmware::BoardPort {
 public:
  void init() {
    REG(kRcgc0) |= (1u << 20) | (1u << 16);            // PWM, ADC0
    REG(kRcgc1) |= (1u << 0) | (1u << 8) | (1u << 9);  // UART0, QEI0, QEI1
    REG(kRcgc2) |= 0x7Fu;                              // GPIO A–G (encoder and PWM pins)
    // UART0 at 9600 8N1: divisor = 50 MHz / (16 · 9600) = 325.52 → IBRD 325, FBRD round(0.52 · 64) = 33.
    REG(kGpioA + 0x420) |= 0x3;  // AFSEL PA0/PA1
    REG(kGpioA + 0x51C) |= 0x3;  // DEN
    REG(kUart0 + 0x030) = 0;     // CTL off while configuring
    REG(kUart0 + 0x024) = 325;
    REG(kUart0 + 0x028) = 33;
    REG(kUart0 + 0x02C) = 0x60;       // LCRH: 8 bits, no parity, 1 stop, FIFOs off (one byte per IRQ)
    REG(kUart0 + 0x038) = (1u << 4);  // IM: receive interrupt
    REG(kUart0 + 0x030) = 0x301;      // CTL: RXE, TXE, UARTEN
    REG(kNvicEnable0) = (1u << 5);    // UART0 is IRQ 5
    // Encoders: QEI enabled, quadrature, PhA edges, position counter free-running over 32 bits.
    for (std::uintptr_t qei : kQei) {
      REG(qei + 0x00C) = 0xFFFFFFFFu;  // MAXPOS
      REG(qei + 0x000) = 0x1;          // CTL: ENABLE
    }
    // PWM generators 0 (left) and 1 (right): count down, A high on load, low on compare.
    for (std::uintptr_t gen = kPwm + 0x040; gen <= kPwm + 0x080; gen += 0x040) {
      REG(gen + 0x010) = kPwmLoad - 1;  // LOAD
      REG(gen + 0x018) = 0;             // CMPA
      REG(gen + 0x01C) = 0;             // CMPB
      REG(gen + 0x020) = 0x0000008C;    // GENA: high at load, low at CMPA down
      REG(gen + 0x024) = 0x0000080C;    // GENB: high at load, low at CMPB down
      REG(gen + 0x000) = 0x1;           // CTL: enable
    }
    REG(kPwm + 0x008) = 0;  // outputs off: bridges open
    // ADC0 sample sequencer 3: one sample of channel 0, processor triggered.
    REG(kAdc0 + 0x000) = 0;        // ACTSS off
    REG(kAdc0 + 0x0A0) = 0;        // SSMUX3: AIN0
    REG(kAdc0 + 0x0A4) = 0x6;      // SSCTL3: END0 | IE0
    REG(kAdc0 + 0x000) = 1u << 3;  // ACTSS: SS3 on
    // SysTick: 1 ms.
    REG(kSysTick + 0x4) = kCpuHz / 1000 - 1;
    REG(kSysTick + 0x8) = 0;
    REG(kSysTick + 0x0) = 0x7;  // CLKSOURCE | TICKINT | ENABLE
  }

  std::int32_t encoder_counts(int wheel) override {
    return static_cast<std::int32_t>(REG(kQei[wheel] + 0x008)) /
           static_cast<std::int32_t>(kEncoderEdgesPerCount);
  }
  void set_drive(int wheel, std::int16_t duty) override {
    const std::uintptr_t gen = kPwm + (wheel == 0 ? 0x040 : 0x080);
    const std::uint32_t magnitude =
        static_cast<std::uint32_t>(duty < 0 ? -duty : duty) * (kPwmLoad - 1) / 255u;
    // Sign-magnitude: PWM on IN1 forwards, on IN2 backwards.
    REG(gen + 0x018) = duty >= 0 ? kPwmLoad - 1 - magnitude : kPwmLoad - 1;
    REG(gen + 0x01C) = duty < 0 ? kPwmLoad - 1 - magnitude : kPwmLoad - 1;
  }
  void enable_drivers(bool on) override { REG(kPwm + 0x008) = on ? 0xFu : 0u; }
  std::uint16_t battery_millivolts() override {
    REG(kAdc0 + 0x028) = 1u << 3;  // PSSI: start SS3
    for (int spin = 0; spin < 10000 && !(REG(kAdc0 + 0x004) & (1u << 3)); ++spin) {
    }
    const std::uint32_t raw = REG(kAdc0 + 0x0A8) & 0x3FF;  // SSFIFO3, 10 bits of 3 V
    REG(kAdc0 + 0x00C) = 1u << 3;                          // ISC
    return static_cast<std::uint16_t>(raw * 15000u / 1023u);
  }
  void uart_write(const char* data, std::size_t length) override {
    for (std::size_t i = 0; i < length; ++i)
      g_tx.push(static_cast<std::uint8_t>(data[i]));
  }
};

Lm3s6965Port g_port;
const aumer::firmware::BoardConfig g_config{};

}  // namespace

extern "C" void SysTick_Handler() {
  g_now_us = g_now_us + 1000;
}

extern "C" void UART0_Handler() {
  while (!(REG(kUart0 + 0x018) & (1u << 4)))
    g_rx.push(static_cast<std::uint8_t>(REG(kUart0 + 0x000)));
  REG(kUart0 + 0x044) = (1u << 4);
}

int main() {
  g_port.init();
  static aumer::firmware::Board board(g_config, g_port);
  for (;;) {
    const std::uint64_t now = g_now_us;
    std::uint8_t byte;
    while (g_rx.pop(byte))
      board.receive(static_cast<char>(byte), now);
    board.service(now);
    while (!(REG(kUart0 + 0x018) & (1u << 5)) && g_tx.pop(byte))
      REG(kUart0 + 0x000) = byte;  // while TX not full
    __asm volatile("wfi");         // sleep until the next tick or byte
  }
}
