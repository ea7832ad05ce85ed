//! A simulated episode as an MCAP log of the kind the agent records (feature `foxglove`): the robot's state as JSON
//! on `ars/sim/<id>/state`, and on the Foxglove channels the frame transforms, the scene (robot and terrain) and the
//! feet in contact, so that Foxglove's 3D panel draws a simulated fall as it draws a robot's.

use crate::foxglove::{base_pose, scene_schema, transforms_schema, RobotView, SchemaInfo};
use crate::robot::Robot;
use crate::state::RobotState;
use crate::terrain::Terrain;
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// Why a log could not be written.
#[derive(Debug, thiserror::Error)]
#[error("writing the episode log: {0}")]
pub struct LogError(#[from] mcap::McapError);

/// An open episode log.
pub struct EpisodeLog<W: Write + Seek> {
    writer: mcap::Writer<W>,
    view: RobotView,
    state: u16,
    tf: u16,
    contacts: u16,
}

fn channel<W: Write + Seek>(
    w: &mut mcap::Writer<W>,
    schema: u16,
    topic: &str,
    encoding: &str,
) -> Result<u16, LogError> {
    Ok(w.add_channel(schema, topic, encoding, &BTreeMap::new())?)
}

fn schema<W: Write + Seek>(w: &mut mcap::Writer<W>, s: &SchemaInfo) -> Result<u16, LogError> {
    Ok(w.add_schema(&s.name, &s.encoding, &s.data)?)
}

impl<W: Write + Seek> EpisodeLog<W> {
    /// Starts the log: its channels, and the scene of `robot` on `terrain` at `time_ns`.
    pub fn create(
        sink: W,
        robot: &Robot,
        id: &str,
        terrain: &Terrain,
        time_ns: u64,
    ) -> Result<Self, LogError> {
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library("ars-sim")
            .create(sink)?;
        let state_schema =
            writer.add_schema("sim.RobotState", "jsonschema", b"{\"type\":\"object\"}")?;
        let tf_schema = schema(&mut writer, &transforms_schema())?;
        let scene_schema = schema(&mut writer, &scene_schema())?;
        let prefix = format!("ars/sim/{id}");
        let state = channel(
            &mut writer,
            state_schema,
            &format!("{prefix}/state"),
            "json",
        )?;
        let tf = channel(&mut writer, tf_schema, &format!("{prefix}/tf"), "protobuf")?;
        let scene = channel(
            &mut writer,
            scene_schema,
            &format!("{prefix}/scene"),
            "protobuf",
        )?;
        let contacts = channel(
            &mut writer,
            scene_schema,
            &format!("{prefix}/contacts"),
            "protobuf",
        )?;
        let view = RobotView::new(robot, id);
        let mut log = Self {
            writer,
            view,
            state,
            tf,
            contacts,
        };
        let bytes = log.view.scene(time_ns, terrain);
        log.write(scene, time_ns, &bytes)?;
        Ok(log)
    }

    fn write(&mut self, channel_id: u16, time_ns: u64, data: &[u8]) -> Result<(), LogError> {
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: 0,
            log_time: time_ns,
            publish_time: time_ns,
        };
        Ok(self.writer.write_to_known_channel(&header, data)?)
    }

    /// One sample of the episode: the state, the transforms and the contacts at `time_ns`.
    pub fn record(&mut self, time_ns: u64, state: &RobotState) -> Result<(), LogError> {
        let json = serde_json::to_vec(state).map_err(|e| mcap::McapError::Io(e.into()))?;
        self.write(self.state, time_ns, &json)?;
        let base = base_pose(state.base_pos, state.base_quat);
        let tf = self.view.transforms(time_ns, &base, &state.q);
        self.write(self.tf, time_ns, &tf)?;
        let contacts = self
            .view
            .contacts(time_ns, &base, &state.q, &state.foot_contact);
        self.write(self.contacts, time_ns, &contacts)
    }

    /// Writes the summary and footer.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.writer.finish()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn an_episode_log_reads_back_with_every_channel() {
        let robot = Robot::load(Robot::shipped_dir().join("a1.toml")).unwrap();
        let mut buf = Cursor::new(Vec::new());
        let mut log = EpisodeLog::create(&mut buf, &robot, "drop", &Terrain::Flat, 0).unwrap();
        let state = RobotState {
            base_quat: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        for i in 0..5 {
            log.record(i * 20_000_000, &state).unwrap();
        }
        log.finish().unwrap();
        let bytes = buf.into_inner();
        let mut counts = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
        }
        let want: BTreeMap<String, i32> = [
            ("ars/sim/drop/contacts", 5),
            ("ars/sim/drop/scene", 1),
            ("ars/sim/drop/state", 5),
            ("ars/sim/drop/tf", 5),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        assert_eq!(counts, want);
    }
}
