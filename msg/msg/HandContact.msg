# One contact between a link of the hand and the grasped object.
# Links are named as in graspkit's hand model: finger by name, link by 0-based index.

# Contact models (SynGrasp's contact types 1, 2, 3).
uint8 HARD_FINGER=0  # point contact with friction: 3 force components
uint8 SOFT_FINGER=1  # adds the moment about the normal: 4 components
uint8 COMPLETE=2     # force and moment: 6 components

string finger    # finger name of the hand model (e.g. "thumb", "index")
uint32 link      # link of that finger, 0-based from the palm
float64 alpha    # position along the link: 0 = link base, 1 = link end
uint8 type       # HARD_FINGER, SOFT_FINGER or COMPLETE
float64 friction # Coulomb friction coefficient; <= 0: the node's configured default
