format: touchcal-session/1
name: block
board:
  marker:
    dictionary: DICT_APRILTAG_36h11
    id: 586
    size: 3.0e-2
  dots:
    - id: 10
      xyz:
        - 0.05
        - 0.0
        - 0.0
    - id: 11
      xyz: [0.0, 0.05, 0.0]
    - id: 12
      xyz: [-0.05, 0.0, 1e-3]
  tolerance:
    in_plane: 1.0e-4
    flatness: 5.0e-5
arms:
  - name: PSM2
    touches:
      - dot: 10
        xyz: [0.1, 0.2, 0.3]
      - dot: 11
        xyz: [0.1, 0.25, 0.3]
      - dot: 12
        xyz: [0.05, 0.2, 0.3]
