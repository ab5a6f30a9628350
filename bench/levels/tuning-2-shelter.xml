<?xml version="1.0" encoding="utf-8"?>
<!-- A bench tuning level (never evaluated on): a pig sheltered by a wooden roof, a pig on an ice pillar. -->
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
    <Block type="RectSmall" material="wood" x="0.8" y="-3.075" rotation="90" />
    <Block type="RectSmall" material="wood" x="2.2" y="-3.075" rotation="90" />
    <Block type="RectMedium" material="wood" x="1.5" y="-2.54" rotation="0" />
    <Pig type="BasicSmall" material="" x="1.5" y="-3.265" rotation="0" />
    <Block type="RectFat" material="ice" x="4.5" y="-3.075" rotation="90" />
    <Pig type="BasicSmall" material="" x="4.5" y="-2.38" rotation="0" />
  </GameObjects>
</Level>
