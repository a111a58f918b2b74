# The Allegro-style 16-joint hand of allegro_style.urdf (SimLab's allegro_hand_description,
# right hand). Fingers: index, middle, ring (joints 0–11), thumb (12–15); link radius
# 12 mm, the fingertip spheres' radius.
urdf: allegro_style.urdf
palm: base_link
tips:
  - {link: link_3.0_tip, name: index}
  - {link: link_7.0_tip, name: middle}
  - {link: link_11.0_tip, name: ring}
  - {link: link_15.0_tip, name: thumb}
link_radius: 0.012
