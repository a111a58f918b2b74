# underactuated1 hand, converted from SynGrasp 2.2 by scripts/convert_syngrasp_models.py
# DH rows are [alpha, a, theta, d]; link transform T = Rz(theta + q) Tz(d) Tx(a) Rx(alpha).
name: underactuated1
length_unit: mm
source: SynGrasp 2.2 SGunderActuated1
fingers:
  - name: finger0
    base:
      - [1, 0, 0, 48]
      - [0, 0, 1, 0]
      - [0, -1, 0, 0]
      - [0, 0, 0, 1]
    dh:
      - [0, 38, 0, 0]
      - [0, 38, 0, 0]
    joints: [finger0_j0, finger0_j1]
    limits:
      - [0, 1.5707963267948966]
      - [0, 1.5707963267948966]
  - name: finger1
    base:
      - [0, 0, -1, 0]
      - [1, 0, 0, 52]
      - [0, -1, 0, 0]
      - [0, 0, 0, 1]
    dh:
      - [0, 38, 0, 0]
      - [0, 38, 0, 0]
    joints: [finger1_j0, finger1_j1]
    limits:
      - [0, 1.5707963267948966]
      - [0, 1.5707963267948966]
  - name: finger2
    base:
      - [-1, 0, 0, -48]
      - [0, 0, -1, 0]
      - [0, -1, 0, 0]
      - [0, 0, 0, 1]
    dh:
      - [0, 38, 0, 0]
      - [0, 38, 0, 0]
    joints: [finger2_j0, finger2_j1]
    limits:
      - [0, 1.5707963267948966]
      - [0, 1.5707963267948966]
