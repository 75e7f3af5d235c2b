"""Print the measurement tables of docs/thesis-notes.md (PD length L, gains gamma, lambda)."""

import numpy as np

import cooplift as cl
from cooplift.analysis import settling_time
sc=cl.load_scenario('thesis/3.2.2')
print("| L (m) | status | HF contact-force ripple 0-3 s (N rms) | max abs f_x (N) | roll/pitch error < 0.01 rad from (s) |")
for L in [0.02,0.05,0.1,0.2,0.5,1.0]:
    sc2=cl.variant(sc,{'attitude.length':L,'simulation.output_dt':0.002})
    tr=cl.simulate(sc2); t=tr.t; f=tr['f'][:,0,2]
    k=25; sm=np.convolve(f,np.ones(k)/k,mode='same'); w=(t>0.1)&(t<3)
    ripple=np.sqrt(np.mean((f-sm)[w]**2))
    ts=settling_time(t, tr['euler_error'][:,:,:2], 0.0, 0.01)
    print(f"| {L} | {tr.meta['status']['message'][:9]} | {ripple:.3f} | {np.abs(tr['f'][:,:,0]).max():.2f} | {ts:.2f} |")
print()
sc=cl.load_scenario('thesis/4.1.3')
print("| gamma (kg s/m) | sum of estimates within 1% of 1.5 kg from (s) | final estimates (kg) |")
for gm in [0.25,0.5,1.0,2.0,4.0]:
    tr=cl.simulate(cl.variant(sc,{'control.estimation.gain':gm})); M=tr['M_hat']
    print(f"| {gm} | {settling_time(tr.t, M.sum(1), 1.5, 0.015):.2f} | {np.round(M[-1],3).tolist()} |")
print()
sc=cl.load_scenario('thesis/4.2.5')
print("| lambda (kg s/m) | every estimate within 0.01 kg of 0.5 kg from (s) |")
for gm in [0.25,0.5,1.0,2.0,4.0]:
    tr=cl.simulate(cl.variant(sc,{'control.estimation.gain':gm})); M=tr['M_hat']
    print(f"| {gm} | {settling_time(tr.t, M, 0.5, 0.01):.2f} |")
