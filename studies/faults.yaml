# @package _global_
# Reliability (hydromj.faults): every fault kind at its default window (25 s, in the learning phase,
# on ram 1; comm_silent on ram 2), 100 trials each, without and with communication (message faults
# only with it). The table (table.md) gives the exploit rms and peak internal force, runaways and the
# learners' interventions per fault.
study:
  name: faults
  metric_phase: exploit
  figure: table
  block_trials: 100
  conditions:
    none: {}
    cell_dropout: {faults.cell_dropout.enabled: true}
    cell_stuck: {faults.cell_stuck.enabled: true}
    cell_spikes: {faults.cell_spikes.enabled: true}
    cell_noise_burst: {faults.cell_noise_burst.enabled: true}
    cell_drift: {faults.cell_drift.enabled: true}
    encoder_glitch: {faults.encoder_glitch.enabled: true}
    encoder_count_loss: {faults.encoder_count_loss.enabled: true}
    valve_stuck: {faults.valve_stuck.enabled: true}
    valve_blockage: {faults.valve_blockage.enabled: true}
    valve_null_shift: {faults.valve_null_shift.enabled: true}
    supply_dip: {faults.supply_dip.enabled: true}
    end_stop: {faults.end_stop.enabled: true}
    weights_nonfinite: {faults.weights_nonfinite.enabled: true}
    comm_none: {comm.enabled: true}
    comm_cell_dropout: {comm.enabled: true, faults.cell_dropout.enabled: true}
    comm_cell_stuck: {comm.enabled: true, faults.cell_stuck.enabled: true}
    comm_cell_spikes: {comm.enabled: true, faults.cell_spikes.enabled: true}
    comm_cell_noise_burst: {comm.enabled: true, faults.cell_noise_burst.enabled: true}
    comm_cell_drift: {comm.enabled: true, faults.cell_drift.enabled: true}
    comm_encoder_glitch: {comm.enabled: true, faults.encoder_glitch.enabled: true}
    comm_encoder_count_loss: {comm.enabled: true, faults.encoder_count_loss.enabled: true}
    comm_comm_loss: {comm.enabled: true, faults.comm_loss.enabled: true}
    comm_comm_delay: {comm.enabled: true, faults.comm_delay.enabled: true}
    comm_comm_reorder: {comm.enabled: true, faults.comm_reorder.enabled: true}
    comm_comm_silent: {comm.enabled: true, faults.comm_silent.enabled: true, faults.comm_silent.ram: 2}
    comm_valve_stuck: {comm.enabled: true, faults.valve_stuck.enabled: true}
    comm_valve_blockage: {comm.enabled: true, faults.valve_blockage.enabled: true}
    comm_valve_null_shift: {comm.enabled: true, faults.valve_null_shift.enabled: true}
    comm_supply_dip: {comm.enabled: true, faults.supply_dip.enabled: true}
    comm_end_stop: {comm.enabled: true, faults.end_stop.enabled: true}
    comm_weights_nonfinite: {comm.enabled: true, faults.weights_nonfinite.enabled: true}
trials: 100
