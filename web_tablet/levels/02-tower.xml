<?xml version="1.0" encoding="utf-8"?>
<Level width="2">
  <Camera x="0" y="0" minWidth="20" maxWidth="25" />
  <Score highScore="0" />
  <Birds>
    <Bird type="BirdRed" />
    <Bird type="BirdRed" />
    <Bird type="BirdYellow" />
  </Birds>
  <Slingshot x="-8" y="-2.5" />
  <GameObjects>
    <Block type="RectSmall" material="wood" x="1.8" y="-3.075" rotation="90" />
    <Block type="RectSmall" material="wood" x="3.2" y="-3.075" rotation="90" />
    <Block type="RectMedium" material="wood" x="2.5" y="-2.54" rotation="0" />
    <Block type="RectSmall" material="wood" x="1.8" y="-2.005" rotation="90" />
    <Block type="RectSmall" material="wood" x="3.2" y="-2.005" rotation="90" />
    <Block type="RectMedium" material="wood" x="2.5" y="-1.47" rotation="0" />
    <Block type="RectSmall" material="wood" x="1.8" y="-0.935" rotation="90" />
    <Block type="RectSmall" material="wood" x="3.2" y="-0.935" rotation="90" />
    <Block type="RectMedium" material="wood" x="2.5" y="-0.4" rotation="0" />
    <Pig type="BasicMedium" material="" x="2.5" y="0.1" rotation="0" />
    <Pig type="BasicSmall" material="" x="4.2" y="-3.265" rotation="0" />
  </GameObjects>
</Level>
