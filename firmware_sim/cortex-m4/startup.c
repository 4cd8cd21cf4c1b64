/* Start-up for the Cortex-M4F on QEMU's mps2-an386: vector table at 0, FPU on, .data copied,
   .bss zeroed, C++ constructors run, then main(); its return value goes to exit() (semihosting). */
#include <stdint.h>
#include <stdlib.h>

extern uint32_t __data_start, __data_end, __data_load, __bss_start__, __bss_end__, __stack_top;
extern void __libc_init_array(void);
extern int main(void);

void reset_handler(void);

/* Any fault or unexpected interrupt ends the run with status 3 instead of hanging. */
static void fault_handler(void) { _Exit(3); }

#define CPACR (*(volatile uint32_t*)0xE000ED88u)

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(&__stack_top), /* initial main stack pointer */
    reset_handler,
    fault_handler,
    fault_handler,
    fault_handler,
    fault_handler,
    fault_handler, /* NMI..UsageFault */
    0,
    0,
    0,
    0,
    fault_handler,
    fault_handler,
    0, /* SVCall, DebugMonitor, reserved */
    fault_handler,
    fault_handler, /* PendSV, SysTick */
};

void reset_handler(void) {
  /* Full access to CP10/CP11 (the single-precision FPU) before any float instruction. */
  CPACR |= 0xFu << 20;
  __asm volatile("dsb\n\tisb" ::: "memory");
  for (uint32_t *src = &__data_load, *dst = &__data_start; dst < &__data_end;) *dst++ = *src++;
  for (uint32_t* dst = &__bss_start__; dst < &__bss_end__;) *dst++ = 0;
  __libc_init_array();
  exit(main());
}
