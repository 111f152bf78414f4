<?xml version='1.0' encoding='utf-8'?>
<TS version="2.1" language="zh_CN">
<context>
    <name>AdvancedSettings</name>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Advanced settings</source>
        <translation>高级设置</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Run</source>
        <translation>运行</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Refinement (EKF)</source>
        <translation>精化（EKF）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>POS check</source>
        <translation>POS 检查</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Tie matching</source>
        <translation>连接点匹配</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Mosaic</source>
        <translation>镶嵌</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Change detection</source>
        <translation>变化检测</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>unset</source>
        <translation>未设置</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>{0}, default {1}</source>
        <translation>{0}，默认 {1}</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Refinement method</source>
        <translation>精化方法</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>How the POS is refined from the tie points: EKF with RTS smoothing (the paper's), the plain EKF, bundle adjustment, or none</source>
        <translation>由连接点精化 POS 的方法：带 RTS 平滑的 EKF（论文方法）、普通 EKF、光束法平差或不精化</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Block datum</source>
        <translation>区块基准</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>What sets the refined block's rotation and scale, which no tie point sees: the GNSS positions, or what the solver left</source>
        <translation>精化后区块的旋转和尺度由什么确定（连接点无法约束）：GNSS 位置，或保持解算结果</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Output GSD (m)</source>
        <translation>输出地面分辨率（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ground sampling distance of the DOMs; unset: the survey's native GSD</source>
        <translation>DOM 的地面采样间隔；未设置：采用航测的原始分辨率</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>DOM compression</source>
        <translation>DOM 压缩方式</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>deflate: lossless; jpeg: YCbCr, lossy, about a sixth of the size (for sending and viewing)</source>
        <translation>deflate：无损；jpeg：YCbCr 有损，约为六分之一大小（用于发送和浏览）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ground/water elevation (m)</source>
        <translation>地面/水面高程（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Elevation of the ground or water surface where there is no DEM; unset: the take-off elevation from the images</source>
        <translation>无 DEM 时地面或水面的高程；未设置：采用影像中的起飞点高程</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Camera</source>
        <translation>相机</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>The camera to map in a multi-sensor folder, as a file name pattern (*_W.JPG) or part (_W); unset: the wide camera</source>
        <translation>多传感器文件夹中要制图的相机，文件名模式（*_W.JPG）或其一部分（_W）；未设置：广角相机</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>GNSS bias (m)</source>
        <translation>GNSS 偏差（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Standard deviation of the GNSS position bias common to the flight (0: none, errors independent per exposure)</source>
        <translation>整个航次共有的 GNSS 位置偏差的标准差（0：无，各曝光误差独立）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Attitude bias (°)</source>
        <translation>姿态偏差（°）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Standard deviation of the attitude/boresight bias common to the flight (0: none)</source>
        <translation>整个航次共有的姿态/视准轴偏差的标准差（0：无）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>GNSS noise (m)</source>
        <translation>GNSS 噪声（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Per-exposure GNSS position noise beside the bias</source>
        <translation>偏差之外每次曝光的 GNSS 位置噪声</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Attitude noise (°)</source>
        <translation>姿态噪声（°）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Per-exposure attitude noise beside the bias</source>
        <translation>偏差之外每次曝光的姿态噪声</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>GNSS bias correlation time (s)</source>
        <translation>GNSS 偏差相关时间（秒）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Correlation time of the GNSS bias (inf: constant over the flight)</source>
        <translation>GNSS 偏差的相关时间（inf：整个航次不变）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Attitude bias correlation time (s)</source>
        <translation>姿态偏差相关时间（秒）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Correlation time of the attitude bias (inf: constant over the flight)</source>
        <translation>姿态偏差的相关时间（inf：整个航次不变）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Tie point sigma (px)</source>
        <translation>连接点中误差（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Standard deviation of a tie point's measurement</source>
        <translation>连接点量测的标准差</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Outlier gate probability</source>
        <translation>粗差门限概率</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Chi-square gate probability: a tie beyond it is rejected</source>
        <translation>卡方门限概率：超出门限的连接点被剔除</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Maximum sweeps</source>
        <translation>最大遍数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>At most this many forward-backward passes of the filter</source>
        <translation>滤波器前向-后向遍历的最多次数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Minimum sweeps</source>
        <translation>最少遍数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>At least this many passes, then until converged</source>
        <translation>至少遍历这么多次，之后直到收敛</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Convergence (px)</source>
        <translation>收敛阈值（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Converged when no footprint moves more than this relative to the flight</source>
        <translation>任何像幅足迹相对航线的移动不超过此值即视为收敛</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Iterations per update</source>
        <translation>每次更新的迭代次数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Iterated-EKF linearisations per update in the first sweep</source>
        <translation>第一遍中每次更新的迭代 EKF 线性化次数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ties per pair</source>
        <translation>每对连接点数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ties of a pair used (spread at random); 0: all of them</source>
        <translation>每个像对使用的连接点数（随机分布）；0：全部</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Robust scale (sigmas)</source>
        <translation>稳健尺度（倍中误差）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Soft-L1 scale of the tie weights, in tie sigmas (as the bundle adjustment)</source>
        <translation>连接点权重的 soft-L1 尺度，以连接点中误差为单位（与光束法平差相同）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smoothing lag (exposures)</source>
        <translation>平滑滞后（曝光数）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Without smoothing: exposures stay this many exposures in the state after their last pair; unset: twice the longest span of a tie pair</source>
        <translation>不平滑时：曝光在最后一个像对之后仍在状态中保留的曝光数；未设置：连接像对最长跨度的两倍</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Estimate the error model</source>
        <translation>估计误差模型</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>The sigmas above are starting values: the error model is estimated from the survey's ties; off: the model as assumed</source>
        <translation>以上中误差为初值：由航测的连接点估计误差模型；关闭：采用假定的模型</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Error model tolerance</source>
        <translation>误差模型容差</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>The error model has converged when no sigma changes by more than this ratio</source>
        <translation>任何中误差的变化比例不超过此值时误差模型收敛</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Error model start</source>
        <translation>误差模型初值</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Estimate the ground's slope</source>
        <translation>估计地面坡度</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>On a ground plane, its slope is estimated with the poses (relative altitude is level over the take-off point while the ground under a flight slopes); off: the plane level</source>
        <translation>在地面平面上，与位姿一起估计其坡度（相对高度以起飞点为水平基准，而航线下的地面是倾斜的）；关闭：平面保持水平</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>diffuse: the first solution under the sigmas above widened to 3.5 m, 3.5° and 5 px, so that a start too tight rejects no tie; assumed: under the sigmas as they are</source>
        <translation>diffuse：第一次求解使用放宽到至少 3.5 m、3.5° 和 5 px 的上述中误差，使过紧的初值不会剔除任何连接点；assumed：按上述中误差原样求解</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Error model rounds</source>
        <translation>误差模型轮数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>At most this many solutions while the error model is estimated</source>
        <translation>估计误差模型时最多求解的次数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ground height sigma (m)</source>
        <translation>地面高程中误差（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Uncertainty of the ground's height against the take-off point the heights refer to</source>
        <translation>地面相对于高程基准起飞点的高程不确定度</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Check image size (px)</source>
        <translation>检查影像尺寸（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Frames are downscaled to this size for the whole-frame matching of the gross-error check</source>
        <translation>粗差检查的整幅匹配中影像缩小到此尺寸</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Minimum inliers</source>
        <translation>最少内点数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Matches a frame pair needs for the gross-error check to judge it</source>
        <translation>粗差检查判断一个像对所需的匹配数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Flip tolerance (°)</source>
        <translation>翻转容差（°）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Degrees from a multiple of 90° within which a rotation is called a flip</source>
        <translation>旋转与 90° 整数倍相差在此度数内即视为翻转</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smallest flip (°)</source>
        <translation>最小翻转（°）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smaller attitude mismatches are left to the EKF</source>
        <translation>更小的姿态偏差交给 EKF 处理</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smallest altitude drift (m)</source>
        <translation>最小高度漂移（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Altitude drifts below this over the flight are left to the EKF</source>
        <translation>航次中小于此值的高度漂移交给 EKF 处理</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smallest position jump (m)</source>
        <translation>最小位置跳变（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Position jumps below this are left to the EKF</source>
        <translation>小于此值的位置跳变交给 EKF 处理</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Repaired position sigma (m)</source>
        <translation>修复位置中误差（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Standard deviation given to a repaired position</source>
        <translation>赋予修复后位置的标准差</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Largest scale ratio</source>
        <translation>最大尺度比</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>A measured/predicted scale beyond this is a false match</source>
        <translation>实测/预测尺度超过此值即为误匹配</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Match gate (share of width)</source>
        <translation>匹配门限（占幅宽比例）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Match gate around the predicted position, as a share of the frame width</source>
        <translation>预测位置周围的匹配门限，以像幅宽度的比例表示</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Hypothesis dominance</source>
        <translation>假设优势倍数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>A pose hypothesis must beat every other by this factor</source>
        <translation>一个位姿假设须以此倍数胜过其他所有假设</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Inlier spread (share of width)</source>
        <translation>内点分布（占幅宽比例）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Flip inliers must span this share of the frame width</source>
        <translation>翻转的内点须覆盖像幅宽度的此比例</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Yaw search (°)</source>
        <translation>航偏角搜索（°）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Residual yaw tried on either frame under each hypothesis</source>
        <translation>每个假设下在两幅影像上尝试的残余航偏角</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Matching image size (px)</source>
        <translation>匹配影像尺寸（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Frames are downscaled to at most this many pixels wide for the tie matching</source>
        <translation>连接点匹配时影像宽度最多缩小到此像素数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Features per frame</source>
        <translation>每幅特征点数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>SIFT features detected per frame</source>
        <translation>每幅影像检测的 SIFT 特征点数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ratio test</source>
        <translation>比值检验</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Lowe's ratio of the best to the second-best match</source>
        <translation>最佳匹配与次佳匹配的 Lowe 比值</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>RANSAC tolerance (px)</source>
        <translation>RANSAC 容差（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>RANSAC inlier tolerance, in downscaled pixels</source>
        <translation>RANSAC 内点容差，以缩小后的像素计</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Search margin (m)</source>
        <translation>搜索边距（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Search margin around the predicted overlap (for the POS error)</source>
        <translation>预测重叠区周围的搜索边距（考虑 POS 误差）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smallest overlap (m²)</source>
        <translation>最小重叠（平方米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Frame pairs overlapping less are not matched</source>
        <translation>重叠小于此值的像对不做匹配</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Minimum matches</source>
        <translation>最少匹配数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>A pair with fewer matches gives no tie</source>
        <translation>匹配数少于此值的像对不产生连接点</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Refinement patch (px)</source>
        <translation>精化窗口（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ground patch for the sub-pixel refinement of the ties; 0: off</source>
        <translation>连接点亚像素精化的地面窗口；0：关闭</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Refinement minimum response</source>
        <translation>精化最小响应</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>A sub-pixel refinement weaker than this is not used</source>
        <translation>弱于此值的亚像素精化不予采用</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Area-based ties</source>
        <translation>区域匹配连接点</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Area-based ties where SIFT finds too few (narrow overlaps)</source>
        <translation>SIFT 匹配过少处（窄重叠）采用区域匹配连接点</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Area template (px)</source>
        <translation>区域模板（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Template length along the overlap band (ground px), a third across</source>
        <translation>沿重叠带的模板长度（地面像素），横向为其三分之一</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Area search radius (px)</source>
        <translation>区域搜索半径（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Search radius of the coarse level, at half resolution</source>
        <translation>粗层的搜索半径（半分辨率）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Area minimum correlation</source>
        <translation>区域最小相关系数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Normalised cross-correlation a template must reach</source>
        <translation>模板须达到的归一化互相关系数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Area patches per pair</source>
        <translation>每对区域模板数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>At most this many area-based templates per pair</source>
        <translation>每个像对最多的区域匹配模板数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Seam feather (px)</source>
        <translation>接缝羽化（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Width of the blend across a seam</source>
        <translation>接缝两侧的融合宽度</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Balance exposures</source>
        <translation>曝光均衡</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Per-frame gain balancing from the overlaps</source>
        <translation>根据重叠区逐幅进行增益均衡</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Remove vignetting</source>
        <translation>去除暗角</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Estimate and remove the radial light fall-off</source>
        <translation>估计并去除径向亮度衰减</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Overview levels</source>
        <translation>金字塔层级</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Overview factors kept while the level is at least 64 px (empty: none)</source>
        <translation>保留的概览倍数（该层不小于 64 像素时）；空：无</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>JPEG quality</source>
        <translation>JPEG 质量</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Quality of a JPEG-compressed DOM (1-100)</source>
        <translation>JPEG 压缩 DOM 的质量（1-100）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Acquisition time</source>
        <translation>采集时间</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>ISO time or interval of the survey; unset: from the frames' EXIF</source>
        <translation>航测的 ISO 时间或时段；未设置：取自影像 EXIF</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Tiles per task</source>
        <translation>每任务瓦片数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>A task composes this many by this many tiles of 512 px</source>
        <translation>每个任务拼接 N×N 个 512 像素瓦片</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Change method</source>
        <translation>变化检测方法</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>difference: the paper's multi-band difference; irmad: IR-MAD, insensitive to a global change of brightness or colour</source>
        <translation>difference：论文的多波段差值法；irmad：IR-MAD，对整体亮度或色彩变化不敏感</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Threshold</source>
        <translation>阈值</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>A value of D, auto (the method's own), or a threshold method (otsu, ksigma, robust, …)</source>
        <translation>D 的数值、auto（方法自带）或阈值方法（otsu、ksigma、robust 等）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>k (sigmas)</source>
        <translation>k（倍标准差）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>The k-sigma threshold: the mean of D plus k standard deviations</source>
        <translation>k-sigma 阈值：D 的均值加 k 倍标准差</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Change probability</source>
        <translation>变化概率</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>IR-MAD: change probability of the chi-square threshold</source>
        <translation>IR-MAD：卡方阈值的变化概率</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Hysteresis</source>
        <translation>滞后比例</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Regions grow down to this fraction of the threshold (1: off)</source>
        <translation>区域向下生长到阈值的此比例（1：关闭）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Band weights</source>
        <translation>波段权重</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Weights of the bands in D (normalised)</source>
        <translation>D 中各波段的权重（归一化）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Minimum region area (m²)</source>
        <translation>最小区域面积（平方米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smaller regions are left out</source>
        <translation>更小的区域被舍去</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Opening radius (px)</source>
        <translation>开运算半径（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Specks thinner than 2 r + 1 px are not changes</source>
        <translation>细于 2r+1 像素的斑点不算变化</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Closing radius (px)</source>
        <translation>闭运算半径（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Gaps up to 2 r px inside one change are bridged</source>
        <translation>同一变化内不超过 2r 像素的空隙被连接</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Merge distance (m)</source>
        <translation>合并距离（米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Fragments of one change closer than this are one region</source>
        <translation>距离小于此值的同一变化碎片合为一个区域</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Radiometric normalisation</source>
        <translation>辐射归一化</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Difference method: per-band gain and offset from invariant pixels</source>
        <translation>差值法：由不变像元估计各波段增益和偏移</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Co-register the epochs</source>
        <translation>两期配准</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Remove the misregistration between the epochs</source>
        <translation>消除两期之间的配准误差</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Local co-registration</source>
        <translation>局部配准</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Also remove local (non-affine) misregistration</source>
        <translation>同时消除局部（非仿射）配准误差</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Shift field block (px)</source>
        <translation>位移场块大小（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Block size of the local shift field</source>
        <translation>局部位移场的块大小</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Leave out calm water</source>
        <translation>排除平静水面</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Leave out areas that are smooth water in both epochs</source>
        <translation>排除两期均为平静水面的区域</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Water texture (DN)</source>
        <translation>水面纹理（DN）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Local grey standard deviation below which a pixel looks like water</source>
        <translation>局部灰度标准差低于此值的像元视为水面</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smallest water area (m²)</source>
        <translation>最小水面面积（平方米）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smooth areas smaller than this are not taken as water</source>
        <translation>小于此值的平滑区域不视为水面</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ignore moved shadows</source>
        <translation>忽略移动的阴影</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Leave out brightness-only differences where one epoch is dark</source>
        <translation>舍去一期较暗处仅亮度不同的差异</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ignore vegetation</source>
        <translation>忽略植被</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Leave out pixels that are vegetation in both epochs</source>
        <translation>舍去两期均为植被的像元</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Smoothing (px)</source>
        <translation>平滑（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Low-pass both epochs before differencing (0: plain)</source>
        <translation>差分前对两期做低通滤波（0：不滤波）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Edge margin (px)</source>
        <translation>边缘余量（像素）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Ignore this many pixels along the edge of the common coverage</source>
        <translation>忽略共同覆盖区边缘的此像素数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Change classes</source>
        <translation>变化等级数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Number of change classes of D on the map and in the report</source>
        <translation>地图和报告中 D 的变化等级数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Output CRS (EPSG)</source>
        <translation>输出坐标系（EPSG）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>EPSG code of the output CRS; unset: the survey's UTM zone</source>
        <translation>输出坐标系的 EPSG 代码；未设置：航测所在的 UTM 带</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Worker processes</source>
        <translation>工作进程数</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Local worker processes; unset: one per core, as the memory budget allows</source>
        <translation>本机工作进程数；未设置：每核一个（内存预算允许时）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Memory budget (MB)</source>
        <translation>内存预算（MB）</translation>
    </message>
    <message>
        <location filename="../../gui/advanced.py" line="1" />
        <source>Memory budget of the whole process tree, workers included</source>
        <translation>整个进程树（含工作进程）的内存预算</translation>
    </message>
</context>
<context>
    <name>ChangePane</name>
    <message>
        <location filename="../../gui/change_pane.py" line="57" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="57" />
        <source>swipe</source>
        <translation>卷帘</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="58" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="58" />
        <source>difference</source>
        <translation>差值</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="68" />
        <source>Auto</source>
        <translation>自动</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="78" />
        <source>Apply weights</source>
        <translation>应用权重</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="87" />
        <source>id</source>
        <translation>编号</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="87" />
        <source>area m²</source>
        <translation>面积 m²</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="87" />
        <source>E</source>
        <translation>东坐标</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="87" />
        <source>N</source>
        <translation>北坐标</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="88" />
        <source>mean D</source>
        <translation>平均 D</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="88" />
        <source>review</source>
        <translation>核查</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="104" />
        <source>View</source>
        <translation>视图</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="109" />
        <source>Threshold D</source>
        <translation>阈值 D</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="110" />
        <source>Band weights</source>
        <translation>波段权重</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="120" />
        <source>Changed area</source>
        <translation>变化面积</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="121" />
        <source>Regions</source>
        <translation>变化区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="122" />
        <source>Legend</source>
        <translation>图例</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="126" />
        <source>Review</source>
        <translation>核查</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="127" />
        <source>No region selected.</source>
        <translation>未选择区域。</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="128" />
        <source>Previous</source>
        <translation>上一个</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="129" />
        <source>Next</source>
        <translation>下一个</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="131" />
        <source>(unreviewed)</source>
        <translation>（未核查）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="137" />
        <source>comment</source>
        <translation>备注</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="138" />
        <source>Save review</source>
        <translation>保存核查</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="139" />
        <source>Draw region</source>
        <translation>手绘区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="140" />
        <source>Draw a region the detector missed: click its corners on the map, double-click or Enter to finish, Esc to cancel</source>
        <translation>手绘漏检区域：在地图上依次点击其角点，双击或按回车结束，按 Esc 取消</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="142" />
        <source>Split</source>
        <translation>拆分</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="143" />
        <source>Cut the current region in parts along a line drawn across it</source>
        <translation>沿穿过当前区域绘制的线将其拆分</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="144" />
        <source>Merge selected</source>
        <translation>合并所选</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="145" />
        <source>Merge the regions selected in the table (Ctrl+click) into one</source>
        <translation>将表中所选区域（Ctrl+单击）合并为一个</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="146" />
        <source>Delete</source>
        <translation>删除</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="147" />
        <source>Undo an edit: delete the current drawn, merged or split region</source>
        <translation>撤销编辑：删除当前手绘、合并或拆分的区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="162" />
        <source>Class</source>
        <translation>类别</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="160" />
        <source>Severity (1–3, 3 most severe)</source>
        <translation>严重程度（1–3，3 为最严重）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="349" />
        <source>Change classes of D, regions seeded above {0:.1f}:</source>
        <translation>D 的变化等级（区域种子阈值 {0:.1f} 以上）：</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="166" />
        <source>Comment</source>
        <translation>备注</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="190" />
        <source>erosion</source>
        <translation>冲刷侵蚀</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="190" />
        <source>scour</source>
        <translation>淘刷</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="190" />
        <source>deposition</source>
        <translation>淤积</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="191" />
        <source>rockfall / collapse</source>
        <translation>落石 / 坍塌</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="192" />
        <source>revetment or dike damage</source>
        <translation>护岸或丁坝损毁</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="193" />
        <source>new construction</source>
        <translation>新建构筑物</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="194" />
        <source>encroachment on the waterway</source>
        <translation>侵占航道</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="195" />
        <source>vegetation</source>
        <translation>植被</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="195" />
        <source>water-level effect</source>
        <translation>水位影响</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="196" />
        <source>false alarm</source>
        <translation>误报</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="196" />
        <source>other</source>
        <translation>其他</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="202" />
        <source>all regions</source>
        <translation>全部区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="202" />
        <source>unreviewed</source>
        <translation>未审核</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="203" />
        <source>reviewed</source>
        <translation>已审核</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="206" />
        <source>any class</source>
        <translation>任意类别</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="210" />
        <source>any size</source>
        <translation>任意面积</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="218" />
        <source>0 (all)</source>
        <translation>0（全部）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="219" />
        <source>Reporting minimum area: smaller regions are left out of the review list (slivers of a few m² are rarely worth a report line)</source>
        <translation>报告最小面积：更小的区域不列入审核列表（几平方米的碎片很少值得写进报告）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="221" />
        <source>Show only the unreviewed (or the reviewed) regions</source>
        <translation>只显示未审核（或已审核）的区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="222" />
        <source>Show only the regions reviewed as this class</source>
        <translation>只显示审核为该类别的区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="223" />
        <source>Show only the regions at least this large</source>
        <translation>只显示不小于该面积的区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="228" />
        <source>Report ≥</source>
        <translation>报告 ≥</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="253" />
        <source>{0} of {1} regions shown</source>
        <translation>显示 {0} / {1} 个区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="255" />
        <source>; {0} smaller than the reporting minimum not reported</source>
        <translation>；{0} 个小于报告最小面积的区域不报告</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="262" />
        <source>One flight: there is no second epoch to compare it with, so no change map. Add the after flight (File → Add after survey…) and Run all (F9).</source>
        <translation>单次航飞：没有第二个时相可供比较，因此没有变化图。请添加后期航飞（文件 → 添加后期航测…）并全部运行（F9）。</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="265" />
        <source>No change map yet: Detect changes (F7).</source>
        <translation>尚无变化图：请检测变化（F7）。</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="337" />
        <source>{0:,.1f} m² ({1:.2f} % of the common coverage)</source>
        <translation>{0:,.1f} m²（占共同覆盖区的 {1:.2f} %）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="355" />
        <source>drawn</source>
        <translation>手绘</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="355" />
        <source>merged</source>
        <translation>合并</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="355" />
        <source>split</source>
        <translation>拆分</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="389" />
        <source>Drawing a region: {0} point(s). Click the corners on the map; double-click or Enter to finish, Backspace to undo, Esc to cancel.</source>
        <translation>正在绘制区域：{0} 个点。在地图上点击角点；双击或按回车结束，退格键撤销，Esc 取消。</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="393" />
        <source>Cut line: {0} point(s). Click across the region; double-click or Enter to cut, Esc to cancel.</source>
        <translation>拆分线：{0} 个点。在区域上横穿点击；双击或按回车拆分，Esc 取消。</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="47" />
        <source>IR-MAD (robust to lighting)</source>
        <translation>IR-MAD（对光照稳健）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="46" />
        <source>Difference (paper)</source>
        <translation>差值法（论文方法）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="48" />
        <source>Ignore moved shadows</source>
        <translation>忽略移动的阴影</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="49" />
        <source>Ignore vegetation</source>
        <translation>忽略植被</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="50" />
        <source>Ignore calm water</source>
        <translation>忽略平静水面</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="52" />
        <source>Surfaces smooth in both epochs are left out as water; untick to find a sand bar deposited on calm water</source>
        <translation>两期都平滑的表面按水面排除；取消勾选可发现平静水面上新淤积的沙洲</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="54" />
        <source>Detect again</source>
        <translation>重新检测</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="118" />
        <source>Change method</source>
        <translation>变化检测方法</translation>
    </message>
</context>
<context>
    <name>EpochQuality</name>
    <message>
        <location filename="../../gui/quality_pane.py" line="94" />
        <source>NIS / dof</source>
        <translation>NIS / 自由度</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="95" />
        <source>exposure (order flown)</source>
        <translation>曝光（按飞行顺序）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="112" />
        <source>No verdict: this run folder was made before the map verdict existed.</source>
        <translation>无结论：该运行文件夹生成于地图结论功能之前。</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="123" />
        <source>median</source>
        <translation>中位数</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="123" />
        <source>p95</source>
        <translation>p95</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="123" />
        <source>points</source>
        <translation>点数</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="125" />
        <source>check points (never used by the solver)</source>
        <translation>检查点（解算从未使用）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="126" />
        <source>fitted ties, refined POS</source>
        <translation>参与拟合的连接点，优化后 POS</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="127" />
        <source>fitted ties, raw POS</source>
        <translation>参与拟合的连接点，原始 POS</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="133" />
        <source>Seams between frames (camera pixels, metres on the ground at {0:.3f} m GSD)</source>
        <translation>影像间接缝（相机像素；地面米数，GSD {0:.3f} m）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="137" />
        <source>Error model: estimated from the ties / assumed</source>
        <translation>误差模型：由连接点估计 / 假定</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="139" />
        <source>not estimated: the POS was not refined (method none)</source>
        <translation>未估计：POS 未优化（方法 none）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="140" />
        <source>not estimated in this run</source>
        <translation>本次运行未估计</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="145" />
        <source>yaw noise per exposure</source>
        <translation>每次曝光的偏航噪声</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="146" />
        <source>tilt noise per exposure</source>
        <translation>每次曝光的倾斜噪声</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="147" />
        <source>horizontal noise per exposure</source>
        <translation>每次曝光的水平噪声</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="148" />
        <source>height noise per exposure</source>
        <translation>每次曝光的高程噪声</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="149" />
        <source>tie point noise</source>
        <translation>连接点噪声</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="156" />
        <source>↑ the flight's errors are more than 1.5 times the assumed ones</source>
        <translation>↑ 本次航飞的误差超过假定值的 1.5 倍</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="159" />
        <source>ground against the take-off point: {0:+.2f} m</source>
        <translation>地面相对起飞点：{0:+.2f} m</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="161" />
        <source>ground slope: {0:.2f} ± {1:.2f} %, up towards {2:.0f}° (grid)</source>
        <translation>地面坡度：{0:.2f} ± {1:.2f} %，上坡方向 {2:.0f}°（坐标北起）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="164" />
        <source>ground level: a slope of {0:.2f} ± {1:.2f} % not seen</source>
        <translation>地面水平：{0:.2f} ± {1:.2f} % 的坡度不显著</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="162" />
        <source>consistent</source>
        <translation>一致</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="162" />
        <source>not within the bounds</source>
        <translation>超出界限</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="163" />
        <source>normalised residuals χ²/dof {0:.2f} (bounds {1:.2f}–{2:.2f}: {3}), {4} round(s)</source>
        <translation>归一化残差 χ²/自由度 {0:.2f}（界限 {1:.2f}–{2:.2f}：{3}），{4} 轮</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="166" />
        <source>estimated</source>
        <translation>估计值</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="166" />
        <source>assumed</source>
        <translation>假定值</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="177" />
        <source>&lt;b&gt;NIS&lt;/b&gt;: none (the filter did not run: the POS was not refined)</source>
        <translation>&lt;b&gt;NIS&lt;/b&gt;：无（滤波未运行：POS 未优化）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="184" />
        <source>&lt;b&gt;NIS&lt;/b&gt; above its bound at {0} of {1} exposures (median NIS/dof {2:.2f}, bound {3:.2f}–{4:.2f})</source>
        <translation>&lt;b&gt;NIS&lt;/b&gt; 超出界限：{1} 次曝光中 {0} 次（NIS/自由度 中位数 {2:.2f}，界限 {3:.2f}–{4:.2f}）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="192" />
        <source>&lt;b&gt;POS check&lt;/b&gt;: {0} repair(s), {1} suspect(s) left as recorded</source>
        <translation>&lt;b&gt;POS 检查&lt;/b&gt;：修复 {0} 处，可疑 {1} 处（保持原记录）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="200" />
        <source>{0} frames ({1})</source>
        <translation>{0} 张影像（{1}）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="206" />
        <source>&lt;b&gt;Frames to blame&lt;/b&gt; ({0}), worst first; click one to select it in the flight path</source>
        <translation>&lt;b&gt;问题影像&lt;/b&gt;（{0}），最差在前；单击可在航迹中选中</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="208" />
        <source>&lt;b&gt;Frames to blame&lt;/b&gt;: none</source>
        <translation>&lt;b&gt;问题影像&lt;/b&gt;：无</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="214" />
        <source>disagrees with its neighbours</source>
        <translation>与相邻影像不一致</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="215" />
        <source>no check point with a neighbour</source>
        <translation>与相邻影像无检查点</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="218" />
        <source>check median {0}</source>
        <translation>检查点中位数 {0}</translation>
    </message>
</context>
<context>
    <name>Exports</name>
    <message>
        <location filename="../../gui/exports.py" line="26" />
        <location filename="../../gui/exports.py" line="43" />
        <source>Open a run with a change map first.</source>
        <translation>请先打开含有变化图的运行目录。</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="28" />
        <source>Export change polygons and rasters to</source>
        <translation>导出变化多边形和栅格到</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="45" />
        <source>Export PDF report</source>
        <translation>导出 PDF 报告</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="52" />
        <source>en</source>
        <comment>the language code of the PDF report (one of: en, zh)</comment>
        <translation>zh</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="65" />
        <source>&lt;b&gt;Waterway Inspector {0}&lt;/b&gt;&lt;br&gt;EKF POS refinement, orthophoto mosaics and multi-band difference change detection for low-overlap UAV river surveys.</source>
        <translation>&lt;b&gt;航道巡检 {0}&lt;/b&gt;&lt;br&gt;基于扩展卡尔曼滤波的 POS 优化、正射影像拼接与多波段差分变化检测，适用于低重叠度无人机河道航测。</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="70" />
        <source>Ctrl+N new inspection · F5 refine POS · F6 build DOMs · F7 detect changes · F9 run all · Esc cancel&lt;br&gt;Ctrl+O open · Ctrl+S save · Ctrl+P PDF report · Ctrl+E export changes&lt;br&gt;Swipe view: drag the divider, ← / → nudge it (Shift: ten times further)</source>
        <translation>Ctrl+N 新建巡检 · F5 优化 POS · F6 生成正射影像 · F7 变化检测 · F9 全部运行 · Esc 取消&lt;br&gt;Ctrl+O 打开 · Ctrl+S 保存 · Ctrl+P PDF 报告 · Ctrl+E 导出变化&lt;br&gt;卷帘视图：拖动分隔线，← / → 微调（Shift：十倍距离）</translation>
    </message>
</context>
<context>
    <name>FlightPathPane</name>
    <message>
        <location filename="../../gui/panes.py" line="104" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="105" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="108" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="109" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="113" />
        <source>Epoch</source>
        <translation>时相</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="132" />
        <source>raw POS</source>
        <translation>原始 POS</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="139" />
        <source>refined POS</source>
        <translation>优化后 POS</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="154" />
        <source>check: disagrees</source>
        <translation>检查：不一致</translation>
    </message>
</context>
<context>
    <name>LayersPane</name>
    <message>
        <location filename="../../gui/panes.py" line="39" />
        <location filename="../../gui/panes.py" line="87" />
        <source>Change map</source>
        <translation>变化图</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="39" />
        <location filename="../../gui/panes.py" line="87" />
        <source>Footprints</source>
        <translation>像片覆盖范围</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="39" />
        <location filename="../../gui/panes.py" line="87" />
        <source>DOMs (before/after)</source>
        <translation>正射影像（前/后）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="48" />
        <source>Up</source>
        <translation>上移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="48" />
        <source>Down</source>
        <translation>下移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="52" />
        <source>Opacity</source>
        <translation>不透明度</translation>
    </message>
</context>
<context>
    <name>MainWindow</name>
    <message>
        <location filename="../../gui/main_window.py" line="62" />
        <source>Waterway Inspector</source>
        <translation>航道巡检 Waterway Inspector</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="80" />
        <source>Layers</source>
        <translation>图层</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="81" />
        <source>Flight path</source>
        <translation>航线</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="82" />
        <source>Change</source>
        <translation>变化</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="83" />
        <source>Map quality</source>
        <translation>地图质量</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="84" />
        <source>EKF residuals</source>
        <translation>EKF 残差</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="85" />
        <source>Log</source>
        <translation>日志</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="135" />
        <location filename="../../gui/main_window.py" line="502" />
        <source>E — N —</source>
        <translation>东 — 北 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="137" />
        <source>GSD —</source>
        <translation>地面分辨率 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="160" />
        <source>&amp;File</source>
        <translation>文件(&amp;F)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="161" />
        <source>&amp;New inspection…</source>
        <translation>新建巡检(&amp;N)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="162" />
        <source>Pick the flights, check them, choose the options and run</source>
        <translation>选择航测、检查数据、设置选项并运行</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="163" />
        <source>&amp;Open project…</source>
        <translation>打开项目(&amp;O)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="164" />
        <source>&amp;Save project</source>
        <translation>保存项目(&amp;S)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="166" />
        <source>Add &amp;before survey…</source>
        <translation>添加前期航测(&amp;B)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="167" />
        <source>Add &amp;after survey…</source>
        <translation>添加后期航测(&amp;A)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="168" />
        <source>Open &amp;run folder…</source>
        <translation>打开运行目录(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="170" />
        <source>Export PDF &amp;report…</source>
        <translation>导出 PDF 报告(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="171" />
        <source>Export change &amp;polygons / GeoTIFF…</source>
        <translation>导出变化多边形 / GeoTIFF(&amp;P)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="172" />
        <source>Recent projects</source>
        <translation>最近的项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="175" />
        <source>&amp;Quit</source>
        <translation>退出(&amp;Q)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="176" />
        <source>&amp;Edit</source>
        <translation>编辑(&amp;E)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="177" />
        <source>&amp;Undo review edit</source>
        <translation>撤销审核修改(&amp;U)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="178" />
        <source>&amp;Redo review edit</source>
        <translation>重做审核修改(&amp;R)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="181" />
        <source>&amp;Process</source>
        <translation>处理(&amp;P)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="182" />
        <source>&amp;Refine POS</source>
        <translation>优化 POS(&amp;R)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="183" />
        <source>Build &amp;DOMs</source>
        <translation>生成正射影像(&amp;D)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="184" />
        <source>Detect &amp;changes</source>
        <translation>变化检测(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="185" />
        <source>Run &amp;all</source>
        <translation>全部运行(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="186" />
        <source>&amp;Cancel</source>
        <translation>取消(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="188" />
        <source>Output C&amp;RS...</source>
        <translation>输出坐标系(&amp;R)...</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="189" />
        <source>Reviewer &amp;name…</source>
        <translation>审核人姓名(&amp;N)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="190" />
        <source>Processing c&amp;luster…</source>
        <translation>处理集群(&amp;L)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="191" />
        <source>&amp;View</source>
        <translation>视图(&amp;V)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="194" />
        <source>&amp;Help</source>
        <translation>帮助(&amp;H)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="195" />
        <source>&amp;About</source>
        <translation>关于(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="196" />
        <source>&amp;Keyboard shortcuts</source>
        <translation>快捷键(&amp;K)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="197" />
        <source>Main</source>
        <translation>主工具栏</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="253" />
        <source>cannot write to the output folder: {0}</source>
        <translation>无法写入输出文件夹：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="296" />
        <source>Start a new inspection or add the before survey first (File menu).</source>
        <translation>请先新建巡检或添加前期航测（文件菜单）。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="311" />
        <source>Processing cluster</source>
        <translation>处理集群</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="312" />
        <source>Dask scheduler address (tcp://host:8786); its workers must see the surveys and the run folder under the same paths. Empty: this computer's cores.</source>
        <translation>Dask 调度器地址（tcp://host:8786）；其工作节点须能以相同路径访问航测影像和运行文件夹。留空：使用本机的处理器核心。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="318" />
        <source>this computer</source>
        <translation>本机</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="319" />
        <source>Processing on: {0}</source>
        <translation>处理位置：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="326" />
        <source>UTM zone of the survey (WGS 84, automatic)</source>
        <translation>测区所在 UTM 带（WGS 84，自动）</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="328" />
        <source>CGCS2000 geographic, EPSG:4490 (computed in its Gauss-Krüger zone)</source>
        <translation>CGCS2000 地理坐标，EPSG:4490（在对应高斯-克吕格带中计算）</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="329" />
        <source>EPSG:{0}, CGCS2000 3-degree Gauss-Krüger, central meridian {1}° E</source>
        <translation>EPSG:{0}，CGCS2000 3 度带高斯-克吕格，中央经线 {1}° E</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="342" />
        <source>Output CRS</source>
        <translation>输出坐标系</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="343" />
        <source>DOMs, change rasters and polygons are written in:</source>
        <translation>正射影像、变化栅格和多边形的输出坐标系：</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="361" />
        <source>Change detection needs an after survey: add it (File menu), then run again.</source>
        <translation>变化检测需要后期航测：请添加（文件菜单）后重新运行。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="395" />
        <source>Click for the map's quality.</source>
        <translation>单击查看地图质量。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="401" />
        <source>GSD {0:.3f} m</source>
        <translation>地面分辨率 {0:.3f} m</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="506" />
        <source>E {0:,.1f}  N {1:,.1f}</source>
        <translation>东 {0:,.1f}  北 {1:,.1f}</translation>
    </message>
</context>
<context>
    <name>MapView</name>
    <message>
        <location filename="../../gui/mapview.py" line="57" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="58" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="89" />
        <source>◀ before</source>
        <translation>◀ 前期</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="90" />
        <source>after ▶</source>
        <translation>后期 ▶</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="448" />
        <source>Zoom to full extent</source>
        <translation>缩放至全图</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="448" />
        <source>Zoom to the before DOM</source>
        <translation>缩放至前期正射影像</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="449" />
        <source>Zoom to the after DOM</source>
        <translation>缩放至后期正射影像</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="449" />
        <source>Zoom to the change map</source>
        <translation>缩放至变化图</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="450" />
        <source>Zoom to the changed regions</source>
        <translation>缩放至变化区域</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="458" />
        <source>Copy coordinate</source>
        <translation>复制坐标</translation>
    </message>
</context>
<context>
    <name>NIS</name>
    <message>
        <location filename="../../gui/panes.py" line="214" />
        <source>NIS/dof: how far each exposure's ties disagree with the POS the filter predicted, in units of the assumed error model (about 1: as assumed). Dashed: its {0:g} % chi-square bound; above it the flight's errors exceed the assumed model there. Many above: the assumed model is too tight for this flight and the refinement estimates its own; the check points, not the NIS, decide the verdict.</source>
        <translation>NIS/自由度：每次曝光的连接点与滤波预测 POS 的不符程度，以假定误差模型为单位（约为 1：与假定相符）。虚线：其 {0:g} % 卡方界限；高于界限表示该处航飞误差超出假定模型。多数高于界限：假定模型对本次航飞过紧，优化会自行估计误差模型；地图结论由检查点决定，而非 NIS。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="229" />
        <source>NIS / dof, within the bound</source>
        <translation>NIS/自由度，界限内</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="232" />
        <source>NIS / dof, above the bound</source>
        <translation>NIS/自由度，超出界限</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="234" />
        <source>bound: chi-square {0:g} %</source>
        <translation>界限：卡方 {0:g} %</translation>
    </message>
</context>
<context>
    <name>NewInspectionDialog</name>
    <message>
        <location filename="../../gui/new_inspection.py" line="86" />
        <source>Images with a position</source>
        <translation>有定位的影像</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="87" />
        <source>Files left out</source>
        <translation>未使用的文件</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="88" />
        <source>Camera</source>
        <translation>相机</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="89" />
        <source>Image size (px)</source>
        <translation>影像尺寸 (px)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="90" />
        <source>Focal length (px)</source>
        <translation>焦距 (px)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="91" />
        <source>Intrinsics from</source>
        <translation>内参来源</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="92" />
        <source>Flight strips</source>
        <translation>航带数</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="93" />
        <source>First exposure</source>
        <translation>首次曝光</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="94" />
        <source>Last exposure</source>
        <translation>末次曝光</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="95" />
        <source>Height above ground (m)</source>
        <translation>相对地面高度 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="96" />
        <source>Native GSD (m)</source>
        <translation>原始地面分辨率 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="97" />
        <source>RTK fixed frames</source>
        <translation>RTK 固定解影像</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="98" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="99" />
        <location filename="../../gui/new_inspection.py" line="316" />
        <location filename="../../gui/new_inspection.py" line="364" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="104" />
        <source>New inspection</source>
        <translation>新建巡检</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="115" />
        <source>e.g. Jiayu reach, spur dikes 3–7</source>
        <translation>例如：嘉鱼河段，丁坝 3–7</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="116" />
        <source>Image folder of the {0} flight</source>
        <translation>{0}航测的影像文件夹</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="117" />
        <source>optional: a later flight of the same reach</source>
        <translation>可选：同一河段的后期航测</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="118" />
        <source>Output (run) folder</source>
        <translation>输出（运行）文件夹</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="119" />
        <source>DEM</source>
        <translation>数字高程模型</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="119" />
        <source>GeoTIFF (*.tif *.tiff)</source>
        <translation>GeoTIFF 文件 (*.tif *.tiff)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="120" />
        <source>Ground / water elevation (m)</source>
        <translation>地面 / 水面高程 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="128" />
        <source>automatic (native)</source>
        <translation>自动（原始分辨率）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="130" />
        <source>lossless (DEFLATE)</source>
        <translation>无损 (DEFLATE)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="131" />
        <source>JPEG: about a sixth of the size, for sending</source>
        <translation>JPEG：约六分之一大小，便于发送</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="133" />
        <source>EKF + RTS smoother (the paper's method)</source>
        <translation>EKF + RTS 平滑（论文方法）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="134" />
        <source>EKF, forward pass only</source>
        <translation>EKF，仅前向滤波</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="134" />
        <source>bundle adjustment</source>
        <translation>光束法平差</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="135" />
        <source>none: the recorded POS</source>
        <translation>不优化：使用记录的 POS</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="139" />
        <source>automatic: the DJI wide camera (_W), else the most frames</source>
        <translation>自动：大疆广角相机（_W），否则取影像最多的相机</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="140" />
        <source>Area of interest</source>
        <translation>关注区域</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="140" />
        <source>GeoJSON (*.geojson *.json)</source>
        <translation>GeoJSON 文件 (*.geojson *.json)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="141" />
        <source>Water mask</source>
        <translation>水体掩膜</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="141" />
        <source>GeoJSON or raster (*.geojson *.json *.tif)</source>
        <translation>GeoJSON 或栅格文件 (*.geojson *.json *.tif)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="143" />
        <source>Before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="143" />
        <source>After</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="152" />
        <source>Run</source>
        <translation>运行</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="153" />
        <source>Cancel</source>
        <translation>取消</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="177" />
        <source>Flights</source>
        <translation>航测</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="179" />
        <source>Inspection name</source>
        <translation>巡检名称</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="180" />
        <source>Before flight</source>
        <translation>前期航测</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="181" />
        <source>After flight</source>
        <translation>后期航测</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="182" />
        <source>Camera (file name pattern)</source>
        <translation>相机（文件名模式）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="183" />
        <source>Processing</source>
        <translation>处理</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="185" />
        <source>Output folder</source>
        <translation>输出文件夹</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="186" />
        <source>DEM (optional)</source>
        <translation>数字高程模型（可选）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="188" />
        <source>Output GSD (m)</source>
        <translation>输出地面分辨率 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="189" />
        <source>DOM storage</source>
        <translation>DOM 存储方式</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="190" />
        <source>POS refinement</source>
        <translation>POS 优化</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="191" />
        <source>Area of interest (optional)</source>
        <translation>关注区域（可选）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="192" />
        <source>Water mask (optional)</source>
        <translation>水体掩膜（可选）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="197" />
        <source>Warnings and problems</source>
        <translation>警告与问题</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="274" />
        <location filename="../../gui/new_inspection.py" line="342" />
        <source>Reading the {0} flight…</source>
        <translation>正在读取{0}航测…</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="310" />
        <location filename="../../gui/new_inspection.py" line="316" />
        <source>{0}: cannot be used: {1}</source>
        <translation>{0}：无法使用：{1}</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="313" />
        <source>{0}: {1} file(s) left out: {2}</source>
        <translation>{0}：{1} 个文件未使用：{2}</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="318" />
        <source>No warning.</source>
        <translation>没有警告。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="344" />
        <source>Ready: one flight gives its DOM, seams and report; add the after flight later to detect changes.</source>
        <translation>就绪：单次航测生成正射影像、接缝精度和报告；之后添加后期航测即可检测变化。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="347" />
        <source>Ready: both flights, their DOMs, the change map and the report.</source>
        <translation>就绪：两次航测、正射影像、变化图和报告。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="353" />
        <source>Choose the folder of the before flight.</source>
        <translation>请选择前期航测的文件夹。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="357" />
        <location filename="../../gui/new_inspection.py" line="364" />
        <source>The {0} flight cannot be used (see Warnings and problems).</source>
        <translation>{0}航测无法使用（见“警告与问题”）。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="360" />
        <source>The {0} flight is not read yet.</source>
        <translation>{0}航测尚未读取。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="366" />
        <source>Choose the output folder.</source>
        <translation>请选择输出文件夹。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="380" />
        <source>The output folder {0} is on removable media (a memory card or USB drive): outputs are slow to write there and lost with the card. Write there anyway?</source>
        <translation>输出文件夹 {0} 位于可移动存储（存储卡或 U 盘）上：写入缓慢，且会随存储卡丢失。仍要写入吗？</translation>
    </message>
</context>
<context>
    <name>PathRow</name>
    <message>
        <location filename="../../gui/new_inspection.py" line="61" />
        <source>Browse…</source>
        <translation>浏览…</translation>
    </message>
</context>
<context>
    <name>ProgressWidget</name>
    <message>
        <location filename="../../gui/tasks.py" line="23" />
        <source>Ready</source>
        <translation>就绪</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="27" />
        <location filename="../../gui/tasks.py" line="44" />
        <location filename="../../gui/tasks.py" line="50" />
        <source>Cancel</source>
        <translation>取消</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="37" />
        <source>Cancelling…</source>
        <translation>正在取消…</translation>
    </message>
</context>
<context>
    <name>ProjectFiles</name>
    <message>
        <location filename="../../gui/project_files.py" line="31" />
        <source>Drop a project file, a run folder or the image folders of a flight.</source>
        <translation>请拖入项目文件、运行文件夹或航测影像文件夹。</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="39" />
        <source>Open project</source>
        <translation>打开项目</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="39" />
        <location filename="../../gui/project_files.py" line="81" />
        <source>Projects (*.wwi)</source>
        <translation>项目文件 (*.wwi)</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="44" />
        <source>Open run folder</source>
        <translation>打开运行目录</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="58" />
        <source>{0} could not be opened: {1}: {2}</source>
        <translation>{0} 无法打开：{1}：{2}</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="63" />
        <source>{0} is not a run folder (it has no run.json): open a run folder or a project file, or start File → New inspection</source>
        <translation>{0} 不是运行文件夹（其中没有 run.json）：请打开运行文件夹或项目文件，或选择 文件 → 新建巡检</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="80" />
        <source>Save project</source>
        <translation>保存项目</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="92" />
        <source>cannot save the project: {0}</source>
        <translation>无法保存项目：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="106" />
        <source>Image folder of the {0} survey</source>
        <translation>{0}航测的影像目录</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="120" />
        <source>The project {0} has unsaved changes. Save them?</source>
        <translation>项目 {0} 有未保存的更改。是否保存？</translation>
    </message>
</context>
<context>
    <name>QualityPane</name>
    <message>
        <location filename="../../gui/quality_pane.py" line="238" />
        <source>Open a run folder or run an inspection: how well its maps fit together is shown here.</source>
        <translation>打开运行文件夹或运行一次巡检：此处显示其地图的拼接质量。</translation>
    </message>
    <message>
        <source>Before</source>
        <translation>前期</translation>
    </message>
    <message>
        <source>After</source>
        <translation>后期</translation>
    </message>
    <message>
        <source>fit for measurement</source>
        <translation>可用于量测</translation>
    </message>
    <message>
        <source>usable with visible seams</source>
        <translation>可用，但有可见接缝</translation>
    </message>
    <message>
        <source>not usable</source>
        <translation>不可用</translation>
    </message>
    <message>
        <source>unverified (no check point)</source>
        <translation>未验证（无检查点）</translation>
    </message>
    <message>
        <source>not judged (the run folder predates the verdict)</source>
        <translation>未评定（该运行文件夹早于地图结论功能）</translation>
    </message>
    <message>
        <location filename="../../gui/quality_pane.py" line="276" />
        <source>{0}: map {1}</source>
        <translation>{0}：地图{1}</translation>
    </message>
</context>
<context>
    <name>ResidualPane</name>
    <message>
        <location filename="../../gui/panes.py" line="251" />
        <source>innovation (px)</source>
        <translation>新息 (像素)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="255" />
        <source>NIS / dof</source>
        <translation>NIS / 自由度</translation>
    </message>
    <message>
        <source>exposure</source>
        <translation>曝光点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="247" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="248" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="252" />
        <location filename="../../gui/panes.py" line="256" />
        <source>exposure (order flown)</source>
        <translation>曝光（按飞行顺序）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="265" />
        <source>Select an exposure in the flight path.</source>
        <translation>请在航线中选择一个曝光点。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="268" />
        <source>Epoch</source>
        <translation>时相</translation>
    </message>
    <message>
        <source>innovation: tie residual before the update (px)</source>
        <translation>新息：更新前的连接点残差 (px)</translation>
    </message>
    <message>
        <source>check points, median (px)</source>
        <translation>检查点，中位数 (px)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="301" />
        <source>map {0}</source>
        <translation>地图{0}</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="310" />
        <source>The filter did not run (POS refinement: none): no innovation and no NIS; the check points still measure the seams.</source>
        <translation>滤波未运行（POS 优化：无）：没有新息和 NIS；检查点仍然测量接缝。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="318" />
        <source>tie innovation (px)</source>
        <translation>连接点新息 (px)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="326" />
        <source>check-point seam (px)</source>
        <translation>检查点接缝 (px)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="330" />
        <source>check: disagrees</source>
        <translation>检查：不一致</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="344" />
        <source>yaw</source>
        <translation>偏航</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="344" />
        <source>tilt</source>
        <translation>倾斜</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="345" />
        <source>height</source>
        <translation>高程</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="345" />
        <source>ties</source>
        <translation>连接点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="348" />
        <source>Error model estimated (assumed): {0}</source>
        <translation>估计的误差模型（假定值）：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="362" />
        <source>{0} #{1} {2}: innovation {3:.2f} px, NIS {4:.2f} (bound {5:.2f}), ties {6:.0f} used / {7:.0f} rejected, correction dE {8:+.2f} m dN {9:+.2f} m dyaw {10:+.2f}°</source>
        <translation>{0} #{1} {2}：新息 {3:.2f} 像素，NIS {4:.2f}（界限 {5:.2f}），连接点 使用 {6:.0f} / 剔除 {7:.0f}，改正 dE {8:+.2f} m dN {9:+.2f} m d偏航 {10:+.2f}°</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="374" />
        <source>agrees with its neighbours</source>
        <translation>与相邻影像一致</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="374" />
        <source>DISAGREES with its neighbours</source>
        <translation>与相邻影像不一致</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="375" />
        <source>no check point with a neighbour</source>
        <translation>与相邻影像无检查点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="376" />
        <source>n/a</source>
        <translation>无</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="377" />
        <source>; check points {0}: {1}</source>
        <translation>；检查点 {0}：{1}</translation>
    </message>
</context>
<context>
    <name>ReviewController</name>
    <message>
        <location filename="../../gui/review_controller.py" line="77" />
        <source>Reviewer name</source>
        <translation>审核人姓名</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="78" />
        <source>Name recorded with every review edit:</source>
        <translation>每次审核记录的姓名：</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="97" />
        <source>{0}: the reviews were not loaded; the file is kept and copied aside before the next save</source>
        <translation>{0}：审核结果未载入；该文件会保留，并在下次保存前另存一份副本</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="168" />
        <source>No region selected.</source>
        <translation>未选择区域。</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="192" />
        <source>Region {0} of {1} (id {2}, {3:.1f} m²)</source>
        <translation>第 {0} / {1} 个区域（编号 {2}，{3:.1f} m²）</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="228" />
        <source>Could not save the review: {0}</source>
        <translation>无法保存审核结果：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="248" />
        <source>the unreadable review file was kept as {0}</source>
        <translation>无法读取的审核文件已另存为 {0}</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="281" />
        <source>The edit was not made: {0}</source>
        <translation>未完成编辑：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="315" />
        <source>Choose the region to split first (Next/Previous or the table).</source>
        <translation>请先选择要拆分的区域（上一个/下一个或在表中选择）。</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="341" />
        <source>The region could not be cut along this line: {0}</source>
        <translation>无法沿此线分割该区域：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="353" />
        <source>Select the regions to merge in the table first (at least two, Ctrl+click).</source>
        <translation>请先在表格中选择要合并的区域（至少两个，Ctrl+单击）。</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="367" />
        <source>Only regions drawn, merged or split by the inspector can be deleted; mark a detected region as a false alarm instead.</source>
        <translation>只能删除巡检人员手绘、合并或拆分的区域；检测到的区域请标记为误报。</translation>
    </message>
</context>
<context>
    <name>TaskRunner</name>
    <message>
        <location filename="../../gui/tasks.py" line="79" />
        <source>A task is already running.</source>
        <translation>已有任务在运行。</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="115" />
        <source>{0}: done</source>
        <translation>{0}：完成</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="125" />
        <location filename="../../gui/tasks.py" line="134" />
        <source>{0}: failed</source>
        <translation>{0}：失败</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="127" />
        <source>{0} could not be shown: {1}</source>
        <translation>{0} 无法显示：{1}</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="141" />
        <source>{0}: cancelled</source>
        <translation>{0}：已取消</translation>
    </message>
</context>
<context>
    <name>ThresholdController</name>
    <message>
        <location filename="../../gui/threshold.py" line="155" />
        <source>exact figures on release (below the precomputed range)</source>
        <translation type="unfinished" />
    </message>
    <message>
        <location filename="../../gui/threshold.py" line="157" />
        <source>Change classes of D at {0:.1f}: on release</source>
        <translation type="unfinished" />
    </message>
</context>
<context>
    <name>Verdict</name>
    <message>
        <location filename="../../gui/panes.py" line="193" />
        <source>Before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="194" />
        <source>After</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="199" />
        <source>fit for measurement</source>
        <translation>可用于量测</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="200" />
        <source>usable with visible seams</source>
        <translation>可用，但有可见接缝</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="201" />
        <source>not usable</source>
        <translation>不可用</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="202" />
        <source>unverified (no check point)</source>
        <translation>未验证（无检查点）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="203" />
        <source>not judged (the run folder predates the verdict)</source>
        <translation>未评定（该运行文件夹早于地图结论功能）</translation>
    </message>
</context>
</TS>