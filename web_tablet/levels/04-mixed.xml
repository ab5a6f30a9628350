<?xml version="1.0" encoding="utf-8"?>
<Level width="2">
  <Camera x="0" y="1" minWidth="20" maxWidth="28" />
  <Score highScore="0" />
  <Birds>
    <Bird type="BirdRed" />
    <Bird type="BirdYellow" />
    <Bird type="BirdBlue" />
    <Bird type="BirdBlack" />
    <Bird type="BirdWhite" />
  </Birds>
  <Slingshot x="-8" y="-2.5" />
  <GameObjects>
    <Block type="RectSmall" material="wood" x="-0.2" y="-3.075" rotation="90" />
    <Block type="RectSmall" material="wood" x="1.2" y="-3.075" rotation="90" />
    <Block type="RectMedium" material="wood" x="0.5" y="-2.54" rotation="0" />
    <Block type="RectSmall" material="ice" x="-0.2" y="-2.005" rotation="90" />
    <Block type="RectSmall" material="ice" x="1.2" y="-2.005" rotation="90" />
    <Block type="RectMedium" material="ice" x="0.5" y="-1.47" rotation="0" />
    <Pig type="BasicSmall" material="" x="0.5" y="-1.125" rotation="0" />
    <TNT type="" x="2" y="-3.17" rotation="0" />
    <Pig type="BasicSmall" material="" x="2" y="-2.605" rotation="0" />
    <Platform type="Platform" material="" x="4.5" y="-1" rotation="0" scaleX="4" scaleY="0.5" />
    <Block type="RectSmall" material="wood" x="3.8" y="-0.415" rotation="90" />
    <Block type="RectSmall" material="wood" x="5.2" y="-0.415" rotation="90" />
    <Block type="RectMedium" material="wood" x="4.5" y="0.12" rotation="0" />
    <Pig type="BasicMedium" material="" x="4.5" y="0.62" rotation="0" />
    <Block type="SquareSmall" material="stone" x="3.4" y="-0.625" rotation="0" />
    <Block type="SquareSmall" material="stone" x="5.6" y="-0.625" rotation="0" />
    <Block type="SquareHole" material="stone" x="6.6" y="-3.08" rotation="0" />
    <Block type="SquareHole" material="stone" x="7.45" y="-3.08" rotation="0" />
    <Block type="RectMedium" material="stone" x="7.025" y="-2.55" rotation="0" />
    <Pig type="BasicBig" material="" x="7.025" y="-1.945" rotation="0" />
    <Block type="Circle" material="wood" x="-1.5" y="-3.12" rotation="0" />
  </GameObjects>
</Level>
