// Cortex-M3 start-up for the LM3S6965: vector table, .data/.bss initialisation, static constructors.
#include <cstdint>

extern "C" {
extern std::uint32_t _etext, _sdata, _edata, _sbss, _ebss, _estack;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int main();
void SysTick_Handler();
void UART0_Handler();

[[noreturn]] void Reset_Handler() {
  std::uint32_t* source = &_etext;
  for (std::uint32_t* d = &_sdata; d < &_edata;)
    *d++ = *source++;
  for (std::uint32_t* d = &_sbss; d < &_ebss;)
    *d++ = 0;
  for (auto* f = __init_array_start; f < __init_array_end; ++f)
    (*f)();
  main();
  for (;;) {
  }
}

void aumer_cut_drive();  // lm3s6965_port.cpp

// A fault, or an interrupt nobody handles: the drive is cut at the registers, then the core waits for the
// watchdog's reset, which restarts the board with its drivers off (review: the PWM kept its last duty).
[[noreturn]] void Default_Handler() {
  aumer_cut_drive();
  for (;;) {
  }
}

// No exceptions, no heap: the few runtime hooks C++ may still reference.
void __cxa_pure_virtual() {
  Default_Handler();
}
void* __dso_handle = nullptr;

__attribute__((section(".isr_vector"), used)) void (*const g_vectors[])() = {
    reinterpret_cast<void (*)()>(&_estack),
    Reset_Handler,
    Default_Handler,  // NMI
    Default_Handler,  // HardFault
    Default_Handler,  // MemManage
    Default_Handler,  // BusFault
    Default_Handler,  // UsageFault
    nullptr,
    nullptr,
    nullptr,
    nullptr,
    Default_Handler,  // SVCall
    Default_Handler,  // DebugMonitor
    nullptr,
    Default_Handler,  // PendSV
    SysTick_Handler,
    Default_Handler,  // IRQ0 GPIOA
    Default_Handler,  // IRQ1 GPIOB
    Default_Handler,  // IRQ2 GPIOC
    Default_Handler,  // IRQ3 GPIOD
    Default_Handler,  // IRQ4 GPIOE
    UART0_Handler,    // IRQ5 UART0
};
}
