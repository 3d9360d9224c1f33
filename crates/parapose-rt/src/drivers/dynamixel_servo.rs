//! One emulated Dynamixel XM430-W350's control table and how it answers Protocol 2.0 instructions
//! (e-Manual addresses and access rules), sans-io: the emulator (`dynamixel_emulator.rs`) feeds it
//! decoded packets and sends the status packets it returns.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use parapose_core::protocol::dynamixel::StatusFault;

use crate::drivers::dynamixel::address;

/// Bytes of the emulated control table (addresses 0 … 146: up to present temperature).
pub const TABLE_LEN: usize = 147;
/// Where the EEPROM area ends: it is writable only while the torque is off.
const EEPROM_END: u16 = 64;
/// The items a host may write: (address, size), the rest is read-only (e-Manual, XM430-W350).
const WRITABLE: [(u16, u16); 33] = [
    (7, 1),    // ID
    (8, 1),    // baud rate
    (9, 1),    // return delay time
    (10, 1),   // drive mode
    (11, 1),   // operating mode
    (12, 1),   // secondary ID
    (13, 1),   // protocol type
    (20, 4),   // homing offset
    (24, 4),   // moving threshold
    (31, 1),   // temperature limit
    (32, 2),   // max voltage limit
    (34, 2),   // min voltage limit
    (36, 2),   // PWM limit
    (38, 2),   // current limit
    (44, 4),   // velocity limit
    (48, 4),   // max position limit
    (52, 4),   // min position limit
    (63, 1),   // shutdown
    (64, 1),   // torque enable
    (65, 1),   // LED
    (68, 1),   // status return level
    (76, 2),   // velocity I gain
    (78, 2),   // velocity P gain
    (80, 2),   // position D gain
    (82, 2),   // position I gain
    (84, 2),   // position P gain
    (88, 2),   // feedforward 2nd gain
    (90, 2),   // feedforward 1st gain
    (98, 1),   // bus watchdog
    (100, 2),  // goal PWM
    (102, 2),  // goal current
    (104, 4),  // goal velocity
    (108, 12), // profile acceleration, profile velocity, goal position
];
/// Operating modes an XM430 has: current, velocity, position, extended position, current-based
/// position, PWM.
const OPERATING_MODES: [u8; 6] = [0, 1, 3, 4, 5, 16];

/// The XM430-W350's model number.
pub const XM430_W350: u16 = 1020;

/// One servo's control table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServoTable {
    bytes: [u8; TABLE_LEN],
}

impl ServoTable {
    /// A servo of `model_number` with `id`, at factory settings but return delay, at `ticks`.
    pub fn new(model_number: u16, id: u8, ticks: i32) -> Self {
        let mut table = Self { bytes: [0; TABLE_LEN] };
        table.put(address::MODEL_NUMBER, &model_number.to_le_bytes());
        table.put(6, &[52]); // firmware version
        table.put(7, &[id]);
        table.put(8, &[1]); // 57 600 bit/s (a pty has none)
        table.put(address::RETURN_DELAY_TIME, &[250]); // 500 µs, the factory value
        table.put(address::OPERATING_MODE, &[3]);
        table.put(13, &[2]); // protocol 2.0
        table.put(31, &[80]);
        table.put(32, &160u16.to_le_bytes());
        table.put(34, &95u16.to_le_bytes());
        table.put(36, &885u16.to_le_bytes());
        table.put(38, &1193u16.to_le_bytes());
        table.put(44, &200u32.to_le_bytes());
        table.put(address::MAX_POSITION_LIMIT, &4095i32.to_le_bytes());
        table.put(address::MIN_POSITION_LIMIT, &0i32.to_le_bytes());
        table.put(63, &[52]);
        table.put(68, &[2]); // status return level: answer all
        table.put(84, &800u16.to_le_bytes());
        table.put(144, &120u16.to_le_bytes()); // 12.0 V
        table.put(146, &30u8.to_le_bytes());
        table.put(address::GOAL_POSITION, &ticks.to_le_bytes());
        table.put(address::PRESENT_POSITION, &ticks.to_le_bytes());
        table
    }

    fn put(&mut self, at: u16, data: &[u8]) {
        let start = usize::from(at);
        if let Some(slot) = self.bytes.get_mut(start..start + data.len()) {
            slot.copy_from_slice(data);
        }
    }

    /// `length` bytes at `at`, or an access error beyond the table.
    pub fn read(&self, at: u16, length: u16) -> Result<&[u8], StatusFault> {
        let start = usize::from(at);
        self.bytes.get(start..start + usize::from(length)).ok_or(StatusFault::Access)
    }

    /// One byte (0 beyond the table).
    pub fn byte(&self, at: u16) -> u8 {
        self.bytes.get(usize::from(at)).copied().unwrap_or(0)
    }

    /// The i32 at `at` (0 beyond the table).
    pub fn int(&self, at: u16) -> i32 {
        self.read(at, 4).ok().and_then(|b| b.try_into().ok()).map_or(0, i32::from_le_bytes)
    }

    /// Whether the torque is on.
    pub fn torque_on(&self) -> bool {
        self.byte(address::TORQUE_ENABLE) == 1
    }

    /// What a host's write of `data` at `at` does: refused with the servo's error, or applied.
    pub fn write(&mut self, at: u16, data: &[u8]) -> Result<(), StatusFault> {
        let end = usize::from(at) + data.len();
        if data.is_empty() || end > TABLE_LEN {
            return Err(if data.is_empty() { StatusFault::DataLength } else { StatusFault::Access });
        }
        let writable = (usize::from(at)..end).all(|a| {
            WRITABLE.iter().any(|&(start, size)| (usize::from(start)..usize::from(start + size)).contains(&a))
        });
        if !writable || (at < EEPROM_END && self.torque_on()) {
            return Err(StatusFault::Access);
        }
        let covers =
            |item: u16, size: usize| usize::from(at) <= usize::from(item) && usize::from(item) + size <= end;
        let value_at = |item: u16, size: usize| &data[usize::from(item - at)..usize::from(item - at) + size];
        if covers(address::OPERATING_MODE, 1)
            && !OPERATING_MODES.contains(&value_at(address::OPERATING_MODE, 1)[0])
        {
            return Err(StatusFault::DataRange);
        }
        if covers(address::TORQUE_ENABLE, 1) && value_at(address::TORQUE_ENABLE, 1)[0] > 1 {
            return Err(StatusFault::DataRange);
        }
        if covers(address::GOAL_POSITION, 4) && self.byte(address::OPERATING_MODE) == 3 {
            let bytes = value_at(address::GOAL_POSITION, 4);
            let goal = i32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
            let (min, max) = (self.int(address::MIN_POSITION_LIMIT), self.int(address::MAX_POSITION_LIMIT));
            if goal < min || goal > max {
                return Err(StatusFault::DataLimit);
            }
        }
        self.put(at, data);
        Ok(())
    }

    /// The servo's own update of a read-only item (present position, hardware error status).
    pub fn set(&mut self, at: u16, data: &[u8]) {
        self.put(at, data);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_xm430_table_answers_as_the_e_manual_says() {
        let mut t = ServoTable::new(XM430_W350, 3, 2048);
        assert_eq!(t.read(0, 2).unwrap(), &1020u16.to_le_bytes());
        assert_eq!(t.read(132, 4).unwrap(), &2048i32.to_le_bytes());
        assert_eq!(t.read(146, 2), Err(StatusFault::Access));
        assert_eq!(t.write(132, &[0, 0, 0, 0]), Err(StatusFault::Access)); // present position: read-only
        assert_eq!(t.write(11, &[2]), Err(StatusFault::DataRange));
        t.write(11, &[3]).unwrap();
        t.write(64, &[1]).unwrap();
        assert_eq!(t.write(11, &[3]), Err(StatusFault::Access)); // EEPROM with torque on
        assert_eq!(t.write(116, &5000i32.to_le_bytes()), Err(StatusFault::DataLimit));
        t.write(116, &100i32.to_le_bytes()).unwrap();
        assert_eq!(t.int(116), 100);
        assert_eq!(t.write(64, &[]), Err(StatusFault::DataLength));
    }
}
