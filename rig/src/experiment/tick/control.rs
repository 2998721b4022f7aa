//! Control stage: the reel controller at its rate, and the spool demand the tick sends.
//!
//! Input: the tick index, whether the controller is in charge of the reel (run mode, or a stop
//! whose reel stays with the controller, [`crate::experiment::supervisor::StopReel`]), the
//! estimation's [`ControlInput`] (Δz m, Δż m/s, Δr m, length m, line speed m/s) and the reel's
//! readings. Output: the spool demand ([`SpoolCommand`]: V or N·m, positive pays out) and the
//! last controller report (logged every row until the next controller step or a hold).
//!
//! The controller runs every `tick_rate_hz / controller_rate_hz` ticks while in charge, when it
//! has its inputs, or without them (on the reel's own length and speed) when it does not use the
//! relative position. The stop's hold ([`Control::hold`]) and the supervisor's pay-out
//! ([`Control::pay_out`]) override the demand afterwards, in that order.

use crate::experiment::seams::{
    ControlInput, ControlReport, Readings, SpoolCommand, SpoolController,
};

/// The control stage's state.
pub struct Control<'a> {
    controller: &'a mut dyn SpoolController,
    divider: u64,
    uses_relative_position: bool,
    demand: SpoolCommand,
    report: Option<ControlReport>,
}

impl<'a> Control<'a> {
    /// `controller` every `divider` ticks; `uses_relative_position`: whether it needs the
    /// feedback's relative position to run.
    pub fn new(
        controller: &'a mut dyn SpoolController,
        divider: u64,
        uses_relative_position: bool,
    ) -> Self {
        Control {
            controller,
            divider,
            uses_relative_position,
            demand: SpoolCommand::Voltage { volts: 0.0 },
            report: None,
        }
    }

    /// The controller's step at `tick` when it is due and `in_charge`.
    pub fn step(
        &mut self,
        tick: u64,
        in_charge: bool,
        input: Option<&ControlInput>,
        readings: &Readings,
    ) {
        if !in_charge || !tick.is_multiple_of(self.divider) {
            return;
        }
        if input.is_none() && self.uses_relative_position {
            return;
        }
        let input = input.copied().unwrap_or(ControlInput {
            length_m: readings.reel.length_m,
            spool_speed_mps: readings.reel.spool_speed_mps,
            ..ControlInput::default()
        });
        let r = self.controller.step(&input);
        self.demand = r.demand;
        self.report = Some(r);
    }

    /// The stop's hold takes the reel: `command` is the demand, the controller reports nothing.
    pub fn hold(&mut self, command: SpoolCommand) {
        self.demand = command;
        self.report = None;
    }

    /// The supervisor's tension pay-out overrides the demand this tick (the report stays).
    pub fn pay_out(&mut self, volts: f64) {
        self.demand = SpoolCommand::Voltage { volts };
    }

    /// The demand to send.
    pub fn demand(&self) -> SpoolCommand {
        self.demand
    }

    /// The last controller report (none after a hold).
    pub fn report(&self) -> Option<&ControlReport> {
        self.report.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Commands the Δz it saw, in volts; counts its steps.
    #[derive(Default)]
    struct Echo(u32);
    impl SpoolController for Echo {
        fn step(&mut self, i: &ControlInput) -> ControlReport {
            self.0 += 1;
            ControlReport::command_only(SpoolCommand::Voltage {
                volts: i.dz_m + i.length_m,
            })
        }
    }

    fn input(dz_m: f64) -> ControlInput {
        ControlInput {
            dz_m,
            ..ControlInput::default()
        }
    }

    fn volts(c: &Control<'_>) -> f64 {
        match c.demand() {
            SpoolCommand::Voltage { volts } => volts,
            SpoolCommand::Torque { .. } => panic!("a voltage"),
        }
    }

    #[test]
    fn the_controller_runs_at_its_rate_while_in_charge() {
        let mut echo = Echo::default();
        let r = Readings::default();
        let mut c = Control::new(&mut echo, 2, true);
        assert_eq!(volts(&c), 0.0, "starts at 0 V");
        c.step(0, true, Some(&input(1.0)), &r);
        c.step(1, true, Some(&input(2.0)), &r);
        assert_eq!(volts(&c), 1.0, "tick 1 is not a controller tick");
        c.step(2, false, Some(&input(3.0)), &r);
        assert_eq!(volts(&c), 1.0, "not in charge");
        c.step(4, true, None, &r);
        assert_eq!(volts(&c), 1.0, "no relative position: it waits");
        assert!(c.report().is_some(), "the last report stays");
        c.step(6, true, Some(&input(4.0)), &r);
        assert_eq!(volts(&c), 4.0);
        assert_eq!(echo.0, 2);
    }

    #[test]
    fn without_the_relative_position_it_runs_on_the_reel_and_hold_and_pay_out_override() {
        let mut echo = Echo::default();
        let mut r = Readings::default();
        r.reel.length_m = 5.0;
        let mut c = Control::new(&mut echo, 1, false);
        c.step(0, true, None, &r);
        assert_eq!(volts(&c), 5.0, "the reel's own length");
        c.pay_out(-3.0);
        assert_eq!(volts(&c), -3.0);
        assert!(c.report().is_some(), "the pay-out keeps the report");
        c.hold(SpoolCommand::Voltage { volts: 0.5 });
        assert_eq!(volts(&c), 0.5);
        assert!(c.report().is_none(), "the hold reports nothing");
    }
}
