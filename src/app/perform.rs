//! The model's contact with the world outside: [`perform`] carries out its queued
//! effects, [`poll`] takes in the worker's news. Both feed their results back through
//! [`update`].

use super::message::{Effect, Message};
use super::model::Model;
use super::picture::write_png;
use super::update::update;
use super::worker::Worker;
use std::path::Path;

/// Carries out the model's queued effects: commands go to the worker, files are
/// written in `dir`, and each result comes back through [`update`].
pub fn perform(m: &mut Model, worker: &Worker, dir: &Path) {
    while !m.outbox.is_empty() {
        let effects = std::mem::take(&mut m.outbox);
        for e in effects {
            match e {
                Effect::Send(c) => worker.send(c),
                Effect::WritePng => {
                    let r = write_png(m, dir);
                    update(m, Message::PngWritten(r));
                }
            }
        }
    }
}

/// Takes the worker's newest update (and its death, if it died) into the model;
/// true if anything arrived.
pub fn poll(m: &mut Model, worker: &Worker) -> bool {
    let mut changed = false;
    if let Some(up) = worker.take() {
        update(m, Message::Worker(Box::new(up)));
        changed = true;
    }
    if m.dead.is_none()
        && let Some(why) = worker.dead()
    {
        update(m, Message::WorkerDied(why));
        changed = true;
    }
    changed
}
