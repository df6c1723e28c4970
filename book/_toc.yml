format: jb-book
root: intro
parts:
  - caption: Orientation
    chapters:
      - file: notation
  - caption: Hopkins 1964
    chapters:
      - file: hopkins2a_phase_plane
      - file: hopkins2b_analog_study
      - file: hopkins3_quasi_optimal
      - file: hopkins4_third_order
      - file: hopkins5_random_inputs
  - caption: Ito 1965
    chapters:
      - file: ito1_hardware
      - file: ito2_locus
      - file: ito2_dead_zone
      - file: ito2_saturation
  - caption: Beyond the theses
    chapters:
      - file: beyond_backlash
  - caption: Verdicts
    chapters:
      - file: claims
  - caption: API reference
    chapters:
      - file: api/index
        sections:
          - file: api/engine
          - file: api/hopkins
          - file: api/ito
          - file: api/hardware
          - file: api/report
          - file: api/data
  - caption: Back matter
    chapters:
      - file: data_tables
      - file: errata
      - file: glossary
      - file: references
