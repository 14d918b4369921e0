//! The firmware on the MPS2 AN386 board (QEMU): the scenario named on the semihosting command
//! line (the first shipped one without), answering measurement lines on the UART, one period a
//! line, in lock-step with whatever sends them (the simulator, a robot's driver). A `# stats`
//! line is answered with `# stats …`: lines, refusals, the instructions a line took (mean and
//! most), the stack's high-water mark. A bad line is answered with 0 V and a `#` reason.
#![no_std]
#![no_main]

mod board;

use core::fmt::Write as _;

use cortex_m_rt::entry;
use omnitrack_firmware::{Firmware, find, scenarios};

/// A panic (there should be none: every input is checked) ends the emulation with exit 1.
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    board::exit(false)
}

/// The longest line read, bytes; a longer one is answered with 0 V and skipped.
const MAX_LINE: usize = 256;

/// An answer being assembled.
struct Out {
    buf: [u8; 512],
    len: usize,
}

impl core::fmt::Write for Out {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let b = s.as_bytes();
        let end = self.len + b.len();
        if end > self.buf.len() {
            return Err(core::fmt::Error);
        }
        self.buf[self.len..end].copy_from_slice(b);
        self.len = end;
        Ok(())
    }
}

/// Builds the firmware into its place in RAM (a static, so its set-up's temporaries are gone
/// from the stack once it returns).
#[inline(never)]
#[allow(clippy::mut_from_ref)] // the reference is to SLOT, not to the config: called once
fn setup(config: &'static omnitrack_firmware::Config, uart: &mut board::Uart) -> &'static mut Firmware<f32> {
    static mut SLOT: core::mem::MaybeUninit<Firmware<f32>> = core::mem::MaybeUninit::uninit();
    let slot = &raw mut SLOT;
    match Firmware::<f32>::new(config) {
        // SAFETY: called once, before anything else touches SLOT.
        Ok(f) => unsafe { (*slot).write(f) },
        Err(e) => {
            let _ = writeln!(uart, "# config {}: {}", config.name, e.0);
            board::exit(false);
        }
    }
}

#[entry]
fn main() -> ! {
    let (mut uart, ticks) = board::start();
    let mut name = [0u8; 64];
    let name = board::command_line(&mut name);
    let config = if name.is_empty() { scenarios::ALL[0] } else { find(name).unwrap_or(scenarios::ALL[0]) };
    let fw = setup(config, &mut uart);
    // the set-up's stack, then the stack painted again: the periods' own peak is measured apart
    let setup_stack = board::stack_used();
    board::paint_stack();
    if !name.is_empty() && name != config.name {
        let _ = writeln!(uart, "# no scenario `{name}`; running `{}`", config.name);
    }
    let mut line = [0u8; MAX_LINE];
    let (mut most, mut total, mut measured) = (0u32, 0u64, 0u32);
    let mut out = Out { buf: [0; 512], len: 0 };
    loop {
        let mut len = 0;
        let mut long = false;
        loop {
            let b = uart.read();
            if b == b'\n' {
                break;
            }
            if len < MAX_LINE {
                line[len] = b;
                len += 1;
            } else {
                long = true;
            }
        }
        out.len = 0;
        if long {
            let _ = writeln!(out, "# a line longer than {MAX_LINE} bytes; answering 0 V\nnan 0 0 0 0");
            uart.write(&out.buf[..out.len]);
            continue;
        }
        let Ok(text) = core::str::from_utf8(&line[..len]) else {
            let _ = writeln!(out, "# a line that is not text; answering 0 V\nnan 0 0 0 0");
            uart.write(&out.buf[..out.len]);
            continue;
        };
        if text.trim() == "# stats" {
            let mean = if measured > 0 { total / u64::from(measured) } else { 0 };
            let _ = writeln!(
                out,
                "# stats scenario={} lines={} refused={} mean_instructions={} max_instructions={} stack_bytes={} setup_stack_bytes={setup_stack}",
                config.name,
                fw.lines,
                fw.refused,
                mean * u64::from(board::INSTRUCTIONS_PER_TICK),
                most * board::INSTRUCTIONS_PER_TICK,
                board::stack_used()
            );
            uart.write(&out.buf[..out.len]);
            continue;
        }
        let t0 = ticks.now();
        let answered = fw.line(text, &mut out);
        let dt = board::Ticks::between(t0, ticks.now());
        match answered {
            Ok(true) => {
                most = most.max(dt);
                total += u64::from(dt);
                measured += 1;
            }
            Ok(false) => {}
            Err(_) => {
                out.len = 0;
                let _ = writeln!(out, "# the answer did not fit its buffer; answering 0 V\nnan 0 0 0 0");
            }
        }
        uart.write(&out.buf[..out.len]);
    }
}
