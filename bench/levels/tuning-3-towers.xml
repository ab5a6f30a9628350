<?xml version="1.0" encoding="utf-8"?>
<!-- A bench tuning level (never evaluated on): a pig on each of two wooden towers, a pig in a stone box, a pig on a high platform. -->
<Level width="2">
  <Camera x="0" y="1" minWidth="20" maxWidth="28" />
  <Score highScore="0" />
  <Birds>
    <Bird type="BirdRed" />
    <Bird type="BirdRed" />
    <Bird type="BirdBlue" />
    <Bird type="BirdYellow" />
  </Birds>
  <Slingshot x="-8" y="-2.5" />
  <GameObjects>
    <Block type="RectSmall" material="wood" x="-1.7" y="-3.075" rotation="90" />
    <Block type="RectSmall" material="wood" x="-0.3" y="-3.075" rotation="90" />
    <Block type="RectMedium" material="wood" x="-1.0" y="-2.54" rotation="0" />
    <Pig type="BasicSmall" material="" x="-1.0" y="-2.195" rotation="0" />
    <Block type="RectSmall" material="wood" x="2.3" y="-3.075" rotation="90" />
    <Block type="RectSmall" material="wood" x="3.7" y="-3.075" rotation="90" />
    <Block type="RectMedium" material="wood" x="3.0" y="-2.54" rotation="0" />
    <Block type="RectSmall" material="wood" x="2.3" y="-2.005" rotation="90" />
    <Block type="RectSmall" material="wood" x="3.7" y="-2.005" rotation="90" />
    <Block type="RectMedium" material="wood" x="3.0" y="-1.47" rotation="0" />
    <Pig type="BasicMedium" material="" x="3.0" y="-0.97" rotation="0" />
    <Block type="SquareHole" material="stone" x="5.6" y="-3.08" rotation="0" />
    <Block type="SquareHole" material="stone" x="6.45" y="-3.08" rotation="0" />
    <Block type="RectMedium" material="stone" x="6.025" y="-2.55" rotation="0" />
    <Pig type="BasicSmall" material="" x="6.025" y="-2.195" rotation="0" />
    <Platform type="Platform" material="" x="8.5" y="1.0" rotation="0" scaleX="3" scaleY="0.5" />
    <Pig type="BasicSmall" material="" x="8.5" y="1.425" rotation="0" />
  </GameObjects>
</Level>
