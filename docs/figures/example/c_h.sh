# attune 0.1.0: cascade law, requirement(s) hbw; models data/pitch.toml
param set MC_PITCH_P 14.38943
param set MC_PITCHRATE_P 0.2317091
param set MC_PITCHRATE_I 0.4606687
param set MC_PITCHRATE_D 0.004963528
param set MC_PITCHRATE_K 1.0
