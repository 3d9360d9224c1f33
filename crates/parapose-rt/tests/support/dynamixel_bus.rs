//! A [`DynamixelEmulator`] (six XM430-W350 on a pty, the thesis plant behind them) running in its
//! own thread, for the Dynamixel driver's tests.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;

use parapose_core::actuator::MotorModel;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::PlantActuators;
use parapose_core::RobotModel;
use parapose_rt::drivers::dynamixel::DynamixelJoint;
use parapose_rt::drivers::dynamixel_emulator::{
    DynamixelEmulator, DynamixelEmulatorConfig, DynamixelEmulatorStats, DynamixelFaults,
};
use parapose_rt::drivers::dynamixel_setup::DynamixelConfig;

/// A mapping unlike the defaults: mixed directions, zeros and a 2:1 transmission on joint 3.
pub fn joints() -> Vec<DynamixelJoint> {
    (0..6u8)
        .map(|k| DynamixelJoint {
            id: 11 + k,
            zero_ticks: 2048 + 100 * i32::from(k),
            direction: if k % 2 == 0 { 1 } else { -1 },
            ticks_per_rev: 4096,
            ratio: if k == 2 { 2.0 } else { 1.0 },
        })
        .collect()
}

/// The emulator running; `finish` stops it and gives it back.
pub struct Bus {
    pub device: String,
    #[allow(dead_code)] // the no-allocation test injects no fault
    pub faults: Arc<DynamixelFaults>,
    stop: Arc<AtomicBool>,
    handle: thread::JoinHandle<(DynamixelEmulatorStats, DynamixelEmulator)>,
}

impl Bus {
    pub fn start() -> Self {
        let actuators = PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 3);
        let config = DynamixelEmulatorConfig { joints: joints(), ..DynamixelEmulatorConfig::default() };
        let plant = RobotModel::new(&thesis_spec()).unwrap();
        let mut emulator = DynamixelEmulator::new(plant.into(), &actuators, &config).unwrap();
        let device = emulator.device().to_string();
        let faults = emulator.faults();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = thread::spawn(move || (emulator.run(&flag, None), emulator));
        Self { device, faults, stop, handle }
    }

    /// The driver's settings for this bus.
    pub fn config(&self) -> DynamixelConfig {
        DynamixelConfig { device: self.device.clone(), joints: joints(), ..DynamixelConfig::default() }
    }

    pub fn finish(self) -> (DynamixelEmulatorStats, DynamixelEmulator) {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}
