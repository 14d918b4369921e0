//! The MPS2 AN386 board as QEMU emulates it: its first UART (CMSDK APB UART at 0x4000_4000),
//! SysTick as an instruction counter, the semihosting command line. On another board this is
//! the file that changes (README, "Put it on your robot").

use core::ptr::{read_volatile, write_volatile};

const UART0: usize = 0x4000_4000;
const DATA: usize = 0x000;
const STATE: usize = 0x004;
const CTRL: usize = 0x008;
const BAUDDIV: usize = 0x010;
const TX_FULL: u32 = 1;
const RX_FULL: u32 = 2;

/// The board at reset: the stack painted (for [`stack_used`]), the UART on, SysTick counting.
pub fn start() -> (Uart, Ticks) {
    paint_stack();
    let uart = Uart::new();
    let peripherals = cortex_m::Peripherals::take().unwrap_or_else(|| exit(false));
    (uart, Ticks::start(peripherals.SYST))
}

/// The board's UART.
pub struct Uart;

impl Uart {
    /// Enables transmit and receive (a baud divisor the model accepts; QEMU ignores the rate).
    pub fn new() -> Self {
        // SAFETY: the CMSDK UART's registers, on the one core, before anything else uses them.
        unsafe {
            write_volatile((UART0 + BAUDDIV) as *mut u32, 16);
            write_volatile((UART0 + CTRL) as *mut u32, 0b11);
        }
        Uart
    }

    /// Waits for a byte.
    pub fn read(&mut self) -> u8 {
        // SAFETY: as above; reading DATA takes the byte out of the receive buffer.
        unsafe {
            while read_volatile((UART0 + STATE) as *const u32) & RX_FULL == 0 {}
            read_volatile((UART0 + DATA) as *const u32) as u8
        }
    }

    /// Sends bytes.
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            // SAFETY: as above.
            unsafe {
                while read_volatile((UART0 + STATE) as *const u32) & TX_FULL != 0 {}
                write_volatile((UART0 + DATA) as *mut u32, u32::from(b));
            }
        }
    }
}

impl core::fmt::Write for Uart {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        self.write(s.as_bytes());
        Ok(())
    }
}

/// SysTick as a counter of instructions: under QEMU's `-icount shift=0` every instruction is
/// one nanosecond, and SysTick runs at the core's 25 MHz, so a tick is 40 instructions.
pub struct Ticks(cortex_m::peripheral::SYST);

/// Instructions per SysTick tick (calibrated by the bench binary with a block of `nop`s).
pub const INSTRUCTIONS_PER_TICK: u32 = 40;

impl Ticks {
    /// Starts SysTick free-running over its 24 bits.
    pub fn start(mut syst: cortex_m::peripheral::SYST) -> Self {
        syst.set_clock_source(cortex_m::peripheral::syst::SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        Ticks(syst)
    }

    /// The counter now (it counts down).
    #[inline(always)]
    pub fn now(&self) -> u32 {
        cortex_m::peripheral::SYST::get_current()
    }

    /// Ticks from `earlier` to `later` (both [`Ticks::now`]).
    #[inline(always)]
    pub fn between(earlier: u32, later: u32) -> u32 {
        earlier.wrapping_sub(later) & 0x00FF_FFFF
    }
}

/// The semihosting command line (QEMU's `-semihosting-config …,arg=NAME`), into `buf`; empty
/// without a debugger or an argument.
pub fn command_line(buf: &mut [u8; 64]) -> &str {
    let mut args = [buf.as_mut_ptr() as usize, buf.len()];
    // SAFETY: SYS_GET_CMDLINE writes at most buf.len() bytes into buf (NUL-terminated) and the
    // length it wrote into args[1], both ours and alive for the call.
    let status = unsafe { cortex_m_semihosting::syscall1(cortex_m_semihosting::nr::GET_CMDLINE, args.as_mut_ptr() as usize) };
    if status != 0 {
        return "";
    }
    let len = buf.iter().position(|&b| b == 0).unwrap_or(0);
    core::str::from_utf8(&buf[..len]).unwrap_or("")
}

/// Ends the emulation with `ok` as its exit code (0 or 1).
pub fn exit(ok: bool) -> ! {
    cortex_m_semihosting::debug::exit(if ok {
        cortex_m_semihosting::debug::EXIT_SUCCESS
    } else {
        cortex_m_semihosting::debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

/// How much of the stack has ever been used, bytes: [`paint_stack`] filled it at start.
pub fn stack_used() -> usize {
    unsafe extern "C" {
        static _stack_start: u32;
        static __ebss: u32;
    }
    // SAFETY: reading the painted region between the end of .bss and the top of the stack.
    unsafe {
        let top = &raw const _stack_start as usize;
        let mut p = &raw const __ebss as usize;
        while p < top && read_volatile(p as *const u32) == PAINT {
            p += 4;
        }
        top - p
    }
}

const PAINT: u32 = 0xDEAD_BEEF;

/// Fills the unused stack with a pattern, so [`stack_used`] can find how deep it went.
#[inline(never)]
pub fn paint_stack() {
    unsafe extern "C" {
        static __ebss: u32;
    }
    let here = cortex_m::register::msp::read() as usize - 64;
    // SAFETY: from the end of .bss up to just below the current stack pointer: unused RAM.
    unsafe {
        let mut p = &raw const __ebss as usize;
        while p < here {
            write_volatile(p as *mut u32, PAINT);
            p += 4;
        }
    }
}
