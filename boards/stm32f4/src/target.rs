//! The board on the chip: bring-up and the devices (see the crate docs for the wiring).

use embedded_hal_bus::spi::ExclusiveDevice;
use embedded_hal_nb::serial::Write as _;
use firmware::cabinet::CabinetPins;
use firmware::hal::Watchdog;
use stm32f4xx_hal::gpio::{AnyPin, Input, Output, PushPull};
use stm32f4xx_hal::pac;
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::serial::{Rx, Serial};
use stm32f4xx_hal::spi::{Mode, Phase, Polarity, Spi};
use stm32f4xx_hal::timer::DelayUs;
use stm32f4xx_hal::watchdog::IndependentWatchdog;

/// A digital input of the cabinet.
pub type In = AnyPin<Input>;
/// A digital output of the cabinet.
pub type Out = AnyPin<Output<PushPull>>;
/// The transducer ADC on SPI1.
pub type Adc = ExclusiveDevice<Spi<pac::SPI1>, Out, DelayUs<pac::TIM5>>;
/// The rate DAC on SPI2.
pub type Dac = ExclusiveDevice<Spi<pac::SPI2>, Out, DelayUs<pac::TIM2>>;

const SPI_MODE: Mode = Mode {
    polarity: Polarity::IdleLow,
    phase: Phase::CaptureOnFirstTransition,
};
const LINK_BAUD: u32 = 115_200;

/// The independent watchdog.
pub struct Iwdg(IndependentWatchdog);

impl Watchdog for Iwdg {
    fn feed(&mut self) {
        self.0.feed();
    }
}

/// Every device of the board, ready to hand to `firmware::cabinet::Cabinet`.
pub struct Devices {
    /// Digital inputs and outputs.
    pub pins: CabinetPins<In, Out>,
    /// Transducer ADC.
    pub adc: Adc,
    /// Rate-command DAC.
    pub dac: Dac,
    /// SRC link.
    pub src: Serial<pac::USART1>,
    /// Elevation (ASC) link.
    pub asc: Rx<pac::USART2>,
    /// Watchdog (running).
    pub watchdog: Iwdg,
}

/// Everything the image needs from the board.
pub struct Board {
    /// The cabinet's devices.
    pub devices: Devices,
    /// What the board does around each scan: nothing on this board.
    pub hooks: Hooks,
    /// SysTick clock [Hz] (the core clock).
    pub core_clock_hz: u32,
}

/// Nothing happens around a scan on this board (the PIL board exchanges its frame there).
pub struct Hooks;

impl Hooks {
    /// Before the first scan; `loop_sp` is the scan loop's stack pointer.
    #[inline(always)]
    pub fn start(&mut self, _loop_sp: u32) {}

    /// After the 20 ms tick, before the scan.
    #[inline(always)]
    pub fn before_scan(&mut self) {}

    /// After the scan.
    #[inline(always)]
    pub fn after_scan(&mut self, _report: &firmware::cabinet::ScanReport) {}
}

/// Start-up failed: the drives stay off (outputs low, or floating with the board's
/// pull-downs) and the core sleeps; the watchdog, if running, resets it.
pub fn halt(_why: &str) -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

/// Brings the board up: clock, outputs low (drives disabled, brakes set) before anything else,
/// inputs, converters, links, the banner on USART1, then the watchdog with
/// `watchdog_timeout_us`. `None` if the peripherals were taken or a link cannot be set up.
pub fn take(image: &str, watchdog_timeout_us: u32) -> Option<Board> {
    let dp = pac::Peripherals::take()?;
    // The clock tree as reset leaves it: HSI 16 MHz, every bus at 16 MHz (see the crate docs).
    let mut rcc = dp.RCC.constrain();
    let core_clock_hz = rcc.clocks.sysclk().raw();
    let a = dp.GPIOA.split(&mut rcc);
    let b = dp.GPIOB.split(&mut rcc);
    let c = dp.GPIOC.split(&mut rcc);
    let d = dp.GPIOD.split(&mut rcc);
    let e = dp.GPIOE.split(&mut rcc);

    let enables = [
        b.pb0.into_push_pull_output().erase(),
        b.pb1.into_push_pull_output().erase(),
        b.pb4.into_push_pull_output().erase(),
        b.pb5.into_push_pull_output().erase(),
        b.pb6.into_push_pull_output().erase(),
        b.pb7.into_push_pull_output().erase(),
        b.pb8.into_push_pull_output().erase(),
        b.pb9.into_push_pull_output().erase(),
    ];
    let brake_releases = [
        b.pb10.into_push_pull_output().erase(),
        b.pb11.into_push_pull_output().erase(),
        c.pc8.into_push_pull_output().erase(),
        c.pc9.into_push_pull_output().erase(),
        c.pc10.into_push_pull_output().erase(),
        c.pc11.into_push_pull_output().erase(),
        c.pc12.into_push_pull_output().erase(),
        d.pd14.into_push_pull_output().erase(),
    ];
    let limits = [
        [
            e.pe0.into_pull_down_input().erase(),
            e.pe1.into_pull_down_input().erase(),
            e.pe2.into_pull_down_input().erase(),
            e.pe3.into_pull_down_input().erase(),
        ],
        [
            e.pe4.into_pull_down_input().erase(),
            e.pe5.into_pull_down_input().erase(),
            e.pe6.into_pull_down_input().erase(),
            e.pe7.into_pull_down_input().erase(),
        ],
        [
            e.pe8.into_pull_down_input().erase(),
            e.pe9.into_pull_down_input().erase(),
            e.pe10.into_pull_down_input().erase(),
            e.pe11.into_pull_down_input().erase(),
        ],
        [
            e.pe12.into_pull_down_input().erase(),
            e.pe13.into_pull_down_input().erase(),
            e.pe14.into_pull_down_input().erase(),
            e.pe15.into_pull_down_input().erase(),
        ],
        [
            d.pd0.into_pull_down_input().erase(),
            d.pd1.into_pull_down_input().erase(),
            d.pd2.into_pull_down_input().erase(),
            d.pd3.into_pull_down_input().erase(),
        ],
        [
            d.pd4.into_pull_down_input().erase(),
            d.pd5.into_pull_down_input().erase(),
            d.pd6.into_pull_down_input().erase(),
            d.pd7.into_pull_down_input().erase(),
        ],
        [
            d.pd8.into_pull_down_input().erase(),
            d.pd9.into_pull_down_input().erase(),
            d.pd10.into_pull_down_input().erase(),
            d.pd11.into_pull_down_input().erase(),
        ],
    ];
    let drive_ready = [
        c.pc0.into_pull_down_input().erase(),
        c.pc1.into_pull_down_input().erase(),
        c.pc2.into_pull_down_input().erase(),
        c.pc3.into_pull_down_input().erase(),
        c.pc4.into_pull_down_input().erase(),
        c.pc5.into_pull_down_input().erase(),
        c.pc6.into_pull_down_input().erase(),
        c.pc7.into_pull_down_input().erase(),
    ];
    let pins = CabinetPins {
        limits,
        drive_ready,
        estop: d.pd12.into_pull_down_input().erase(),
        rotation_home: d.pd13.into_pull_down_input().erase(),
        enables,
        brake_releases,
    };

    let adc_bus = dp.SPI1.spi(
        (Some(a.pa5), Some(a.pa6), Some(a.pa7)),
        SPI_MODE,
        1.MHz(),
        &mut rcc,
    );
    let adc = ExclusiveDevice::new(
        adc_bus,
        a.pa4.into_push_pull_output().erase(),
        dp.TIM5.delay_us(&mut rcc),
    )
    .ok()?;
    let dac_bus = dp.SPI2.spi(
        (Some(b.pb13), Some(b.pb14), Some(b.pb15)),
        SPI_MODE,
        1.MHz(),
        &mut rcc,
    );
    let dac = ExclusiveDevice::new(
        dac_bus,
        b.pb12.into_push_pull_output().erase(),
        dp.TIM2.delay_us(&mut rcc),
    )
    .ok()?;
    let mut src = dp
        .USART1
        .serial((a.pa9, a.pa10), LINK_BAUD.bps(), &mut rcc)
        .ok()?;
    let asc = dp.USART2.rx(a.pa3, LINK_BAUD.bps(), &mut rcc).ok()?;

    // The banner, then a frame delimiter so that the SRC's decoder starts clean.
    for part in [
        image,
        " (stm32f4, STM32F405, HSI 16 MHz): SPI1 ADC, SPI2 DAC, USART1 SRC, USART2 ASC, IWDG; \
         scan 20 ms\r\n\0",
    ] {
        for &byte in part.as_bytes() {
            let _ = nb::block!(src.write(byte));
        }
    }
    let _ = nb::block!(src.flush());

    let mut iwdg = IndependentWatchdog::new(dp.IWDG);
    iwdg.start((watchdog_timeout_us / 1_000).millis());
    Some(Board {
        devices: Devices {
            pins,
            adc,
            dac,
            src,
            asc,
            watchdog: Iwdg(iwdg),
        },
        hooks: Hooks,
        core_clock_hz,
    })
}
