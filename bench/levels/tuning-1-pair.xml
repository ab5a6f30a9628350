<?xml version="1.0" encoding="utf-8"?>
<!-- A bench tuning level (never evaluated on): two pigs in the open at different distances, a wooden crate. -->
<Level width="2">
  <Camera x="0" y="0" minWidth="20" maxWidth="25" />
  <Score highScore="0" />
  <Birds>
    <Bird type="BirdRed" />
    <Bird type="BirdRed" />
    <Bird type="BirdRed" />
  </Birds>
  <Slingshot x="-8" y="-2.5" />
  <GameObjects>
    <Pig type="BasicSmall" material="" x="-0.5" y="-3.265" rotation="0" />
    <Block type="SquareSmall" material="wood" x="3" y="-3.285" rotation="0" />
    <Pig type="BasicMedium" material="" x="5" y="-3.1" rotation="0" />
  </GameObjects>
</Level>
