# three_fingered hand, converted from SynGrasp 2.2 by scripts/convert_syngrasp_models.py
# DH rows are [alpha, a, theta, d]; link transform T = Rz(theta + q) Tz(d) Tx(a) Rx(alpha).
name: three_fingered
length_unit: mm
source: SynGrasp 2.2 SG3Fingered
fingers:
  - name: finger0
    base:
      - [1, 0, 0, 50]
      - [0, 0, 1, 0]
      - [0, -1, 0, 0]
      - [0, 0, 0, 1]
    dh:
      - [0, 50, 0, 0]
      - [0, 50, 0, 0]
    joints: [finger0_j0, finger0_j1]
    limits:
      - [0, 1.5707963267948966]
      - [0, 1.5707963267948966]
  - name: finger1
    base:
      - [-0.4999999999999998, -0.8660254037844387, 0, 0]
      - [0.8660254037844387, -0.4999999999999998, 0, 0]
      - [0, 0, -1, 0]
      - [0, 0, 0, 1]
    dh:
      - [1.5707963267948966, 50, 0, 0]
      - [0, 50, 0, 0]
      - [0, 50, 0, 0]
    joints: [finger1_j0, finger1_j1, finger1_j2]
    limits:
      - [0, 1.5707963267948966]
      - [0, 1.5707963267948966]
      - [0, 1.5707963267948966]
  - name: finger2
    base:
      - [-0.4999999999999998, 0.8660254037844387, 0, 0]
      - [-0.8660254037844387, -0.4999999999999998, 0, 0]
      - [0, 0, -1, 0]
      - [0, 0, 0, 1]
    dh:
      - [1.5707963267948966, 50, 0, 0]
      - [0, 50, 0, 0]
      - [0, 50, 0, 0]
    joints: [finger2_j0, finger2_j1, finger2_j2]
    limits:
      - [0, 1.5707963267948966]
      - [0, 1.5707963267948966]
      - [0, 1.5707963267948966]
